// The root locus of a single-loop design: its branches over the loop gain k (k = 1 is the design),
// the open-loop poles (×) and zeros (○), the region Ω shaded outside, and the closed-loop poles at
// the current gain (filled squares) — drag one along its branch, or use the keyboard, to change k.
//
// config (from pendulab.web.locus.locus_config): view [re0, re1, im0, im1], gains [k_i], branches
// [[[re, im] per k_i] per branch] (as JSON text), open [[re, im]], zeros [[re, im]], fixed [[re, im]], poles
// [[re, im]], k, discrete, omega {slope, sigma} (s-plane) or {inside: [[re, im]]} (the z-plane's Ω
// as a polygon), x_label, y_label, text.
//
// While dragging, the view snaps to the nearest sampled point of the locus and shows every pole at
// that sample's gain at once (no round trip); it emits `drag` {s: [re, im], final} at most every
// 60 ms and on release, and the server answers with `set` {k, poles, text, seq}: the exact gain nearest
// the point (pendulab.control.closed_loop.GainLoop.gain_nearest) and its poles.  Keys (the chart is
// a slider, role="slider"): ←/↓ and →/↑ change k by 5 % (Shift: 25 %), PageDown/PageUp halve and
// double it, Home goes back to the design (k = 1); each emits `gain` {k}.  Requests carry a number
// (seq); `set` names the last one it answers (window.pendulabLocus.answered).  A new design of the
// page replaces `config` (with its design number, config.design): the view redraws in place.

import { niceStep, svg, tickText } from "svg_kit";

const COLORS = ["#1f5f8b", "#2e8b57", "#8e44ad", "#d35400", "#16a085", "#7f8c8d", "#2c3e50", "#b7950b"];
const PAD = { left: 58, right: 14, top: 14, bottom: 40 };

function label(v, step) {
  return tickText(v, step).replace("-", "−");
}

export default {
  template: `
    <div class="pl-locus">
      <svg ref="svg" tabindex="0" role="slider" aria-orientation="horizontal"
           style="width:100%;height:calc(100% - 2.8em);display:block;outline-offset:2px;touch-action:none"></svg>
      <div ref="live" class="pl-muted" aria-live="polite" style="height:2.8em;overflow:hidden;font-size:12px"></div>
    </div>`,
  props: { config: Object },
  mounted() {
    // what tests and the benchmark read: requests sent (numbered), the last one answered, the
    // design drawn (config.design, the page's design number) and when it was drawn
    this.probe = { sent: [], dragging: false, updates: 0, seq: 0, answered: 0, answeredAt: null,
      design: null, drawnAt: null };
    window.pendulabLocus = this.probe;
    const el = this.$refs.svg;
    this.lastSent = 0;
    el.addEventListener("pointerdown", (e) => this.down(e));
    el.addEventListener("pointermove", (e) => this.move(e));
    el.addEventListener("pointerup", (e) => this.up(e));
    el.addEventListener("pointercancel", (e) => this.up(e));
    el.addEventListener("keydown", (e) => this.key(e));
    this.configure(this.config);
    this.observer = new ResizeObserver(() => this.draw());
    this.observer.observe(el);
  },
  watch: {
    // a new design: the page replaces the config prop (NiceGUI's update) and the same view redraws
    config(c) {
      if (c && c.design !== this.cfg.design) this.configure(c);
    },
  },
  unmounted() {
    if (this.observer) this.observer.disconnect();
    if (this.timer) clearTimeout(this.timer);
  },
  methods: {
    configure(c) {
      // the branches come as one JSON text (pendulab.web.locus.locus_config)
      this.cfg = typeof c.branches === "string" ? { ...c, branches: JSON.parse(c.branches) } : c;
      this.k = this.cfg.k;
      this.poles = this.cfg.poles;
      Object.assign(this.probe, { k: this.k, poles: this.poles, config: this.cfg, design: this.cfg.design });
      this.draw();
      this.announce(this.cfg.text);
      this.probe.drawnAt = performance.now();
    },
    // -- geometry --------------------------------------------------------------------------------
    view() {
      // the z-plane at one scale on both axes (the unit circle a circle); the s-plane as configured
      if (!this.cfg.discrete) return this.cfg.view;
      const [x0, x1, y0, y1] = this.cfg.view;
      const [w, h] = this.size();
      const pw = w - PAD.left - PAD.right, ph = h - PAD.top - PAD.bottom;
      const u = Math.max((x1 - x0) / pw, (y1 - y0) / ph);
      const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
      return [cx - (u * pw) / 2, cx + (u * pw) / 2, cy - (u * ph) / 2, cy + (u * ph) / 2];
    },
    size() {
      // measured once per drawing (draw() forgets it): px() runs for every point of every branch
      if (!this.sz) {
        const r = this.$refs.svg.getBoundingClientRect();
        this.sz = [Math.max(r.width, 200), Math.max(r.height, 160)];
      }
      return this.sz;
    },
    px(p) {
      const [w, h] = this.size();
      const [x0, x1, y0, y1] = this.view();
      return [
        PAD.left + ((p[0] - x0) / (x1 - x0)) * (w - PAD.left - PAD.right),
        PAD.top + ((y1 - p[1]) / (y1 - y0)) * (h - PAD.top - PAD.bottom),
      ];
    },
    fromPx(x, y) {
      const [w, h] = this.size();
      const [x0, x1, y0, y1] = this.view();
      return [
        x0 + ((x - PAD.left) / (w - PAD.left - PAD.right)) * (x1 - x0),
        y1 - ((y - PAD.top) / (h - PAD.top - PAD.bottom)) * (y1 - y0),
      ];
    },
    // -- drawing ---------------------------------------------------------------------------------
    draw() {
      const el = this.$refs.svg;
      this.sz = null;
      const [w, h] = this.size();
      el.setAttribute("viewBox", `0 0 ${w} ${h}`);
      while (el.firstChild) el.removeChild(el.firstChild);
      const cfg = this.cfg;
      const [x0, x1, y0, y1] = this.view();
      const defs = svg("defs", {}, el);
      const clip = svg("clipPath", { id: "pl-locus-clip" }, defs);
      svg("rect", { x: PAD.left, y: PAD.top, width: w - PAD.left - PAD.right, height: h - PAD.top - PAD.bottom }, clip);
      const plot = svg("g", { "clip-path": "url(#pl-locus-clip)" }, el);
      this.drawOmega(plot);
      // grid and axes
      const axes = svg("g", { stroke: "#e3e7eb", "stroke-width": 1 }, el);
      const sx = niceStep(x1 - x0, 6), sy = niceStep(y1 - y0, 5);
      const ticks = svg("g", { fill: "#56606b", "font-size": 11, "font-family": "sans-serif" }, el);
      for (let v = Math.ceil(x0 / sx) * sx; v <= x1 + 1e-9 * sx; v += sx) {
        const [px] = this.px([v, 0]);
        svg("line", { x1: px, x2: px, y1: PAD.top, y2: h - PAD.bottom }, axes);
        svg("text", { x: px, y: h - PAD.bottom + 14, "text-anchor": "middle" }, ticks).textContent = label(v, sx);
      }
      for (let v = Math.ceil(y0 / sy) * sy; v <= y1 + 1e-9 * sy; v += sy) {
        const [, py] = this.px([0, v]);
        svg("line", { x1: PAD.left, x2: w - PAD.right, y1: py, y2: py }, axes);
        svg("text", { x: PAD.left - 6, y: py + 4, "text-anchor": "end" }, ticks).textContent = label(v, sy);
      }
      const [ox, oy] = this.px([0, 0]);
      const zero = svg("g", { stroke: "#9aa3ad", "stroke-width": 1 }, plot);
      svg("line", { x1: ox, x2: ox, y1: PAD.top, y2: h - PAD.bottom }, zero);
      svg("line", { x1: PAD.left, x2: w - PAD.right, y1: oy, y2: oy }, zero);
      if (cfg.discrete) {
        const [cx, cy] = this.px([0, 0]);
        const [ex] = this.px([1, 0]);
        const [, ey] = this.px([0, 1]);
        svg("ellipse", { cx, cy, rx: Math.abs(ex - cx), ry: Math.abs(cy - ey), fill: "none", stroke: "#2c3e50",
          "stroke-dasharray": "4 3", "data-unit-circle": "1" }, plot);
      }
      svg("text", { x: (PAD.left + w - PAD.right) / 2, y: h - 6, "text-anchor": "middle" }, ticks).textContent = cfg.x_label;
      const yl = svg("text", { x: 14, y: (PAD.top + h - PAD.bottom) / 2, "text-anchor": "middle",
        transform: `rotate(-90 14 ${(PAD.top + h - PAD.bottom) / 2})` }, ticks);
      yl.textContent = cfg.y_label;
      // branches
      cfg.branches.forEach((br, j) => {
        const pts = br.map((p) => this.px(p).map((v) => v.toFixed(1)).join(",")).join(" ");
        svg("polyline", { points: pts, fill: "none", stroke: COLORS[j % COLORS.length], "stroke-width": 2,
          "stroke-linejoin": "round", opacity: 0.85 }, plot).dataset.branch = j;
      });
      // open-loop poles ×, zeros ○, fixed poles (the states the loop does not see) ◇
      for (const p of cfg.open) {
        const [x, y] = this.px(p);
        svg("path", { d: `M${x - 5},${y - 5}L${x + 5},${y + 5}M${x + 5},${y - 5}L${x - 5},${y + 5}`,
          stroke: "#2c3e50", "stroke-width": 2 }, plot);
      }
      for (const p of cfg.zeros) {
        const [x, y] = this.px(p);
        svg("circle", { cx: x, cy: y, r: 5, fill: "white", stroke: "#2c3e50", "stroke-width": 2 }, plot);
      }
      for (const p of cfg.fixed) {
        const [x, y] = this.px(p);
        svg("path", { d: `M${x},${y - 6}L${x + 6},${y}L${x},${y + 6}L${x - 6},${y}Z`, fill: "none",
          stroke: "#7f8c8d", "stroke-width": 1.5 }, plot);
      }
      this.marks = svg("g", {}, plot);
      this.drawPoles(this.poles);
      this.$refs.svg.setAttribute("aria-valuenow", String(this.k));
      this.$refs.svg.setAttribute("aria-valuemin", String(cfg.gains[0]));
      this.$refs.svg.setAttribute("aria-valuemax", String(cfg.gains[cfg.gains.length - 1]));
      this.$refs.svg.setAttribute("aria-label", "root locus: loop gain k (1 = the design); arrows change it");
    },
    drawOmega(g) {
      const om = this.cfg.omega || {};
      const [x0, x1, y0, y1] = this.view();
      const shade = { fill: "rgba(192, 57, 43, 0.10)", stroke: "none" };
      const poly = (pts) => svg("polygon", { points: pts.map((p) => this.px(p).join(",")).join(" "), ...shade }, g);
      if (om.slope) {  // outside the damping cone |Im| ≤ slope·|Re|, Re < 0
        const big = 4 * Math.max(Math.abs(x0), Math.abs(x1), Math.abs(y0), Math.abs(y1));
        poly([[0, 0], [-big, om.slope * big], [-big, big], [big, big], [big, 0]]);
        poly([[0, 0], [-big, -om.slope * big], [-big, -big], [big, -big], [big, 0]]);
      }
      if (om.sigma) poly([[-om.sigma, y0 - 1], [-om.sigma, y1 + 1], [x1 + 1, y1 + 1], [x1 + 1, y0 - 1]]);
      if (om.inside) {  // the z-plane: Ω is a closed region (e^{sT} of the s-plane one), shade the rest
        const [w, h] = this.size();
        const ring = om.inside.map((p) => this.px(p).map((v) => v.toFixed(1)).join(",")).join("L");
        svg("path", { d: `M0,0H${w}V${h}H0ZM${ring}Z`, "fill-rule": "evenodd", "data-omega": "inside", ...shade }, g);
      }
    },
    drawPoles(poles) {
      const g = this.marks;
      while (g.firstChild) g.removeChild(g.firstChild);
      poles.forEach((p, i) => {
        const [x, y] = this.px(p);
        const r = svg("rect", { x: x - 6, y: y - 6, width: 12, height: 12, rx: 2, fill: "#c0392b",
          stroke: "white", "stroke-width": 1.5, style: "cursor:grab" }, g);
        r.dataset.pole = i;
        const t = svg("title", {}, r);
        t.textContent = `closed-loop pole ${p[0].toPrecision(4)}${p[1] >= 0 ? "+" : "−"}${Math.abs(p[1]).toPrecision(4)}j at k = ${this.k.toPrecision(4)}`;
      });
    },
    announce(text) {
      this.$refs.live.textContent = text;
      this.$refs.svg.setAttribute("aria-valuetext", text);
    },
    // -- dragging --------------------------------------------------------------------------------
    eventPoint(e) {
      const r = this.$refs.svg.getBoundingClientRect();
      return this.fromPx(e.clientX - r.left, e.clientY - r.top);
    },
    nearestSample(s) {
      // the sampled locus point nearest s, in pixels (the axes need not have equal scales)
      const [px, py] = this.px(s);
      let best = [Infinity, 0, 0];
      this.cfg.branches.forEach((br, j) => {
        br.forEach((p, i) => {
          const [x, y] = this.px(p);
          const d = (x - px) ** 2 + (y - py) ** 2;
          if (d < best[0]) best = [d, i, j];
        });
      });
      return best;
    },
    down(e) {
      const s = this.eventPoint(e);
      const [d] = this.nearestSample(s);
      if (d > 24 * 24) return;  // only on (or near) the locus
      this.$refs.svg.setPointerCapture(e.pointerId);
      this.probe.dragging = true;
      this.dragMove(s, false);
      e.preventDefault();
    },
    move(e) {
      if (!this.probe.dragging) return;
      this.dragMove(this.eventPoint(e), false);
    },
    up(e) {
      if (!this.probe.dragging) return;
      this.probe.dragging = false;
      this.dragMove(this.eventPoint(e), true);
    },
    dragMove(s, final) {
      const [, i, j] = this.nearestSample(s);
      const at = this.cfg.branches.map((br) => br[i]);  // every pole at the sample's gain
      this.k = this.cfg.gains[i];
      this.drawPoles(at);
      const target = this.cfg.branches[j][i];
      const now = performance.now();
      const send = () => {
        this.lastSent = performance.now();
        const seq = ++this.probe.seq;
        this.probe.sent.push({ s: target, final, seq, at: this.lastSent });
        this.$emit("drag", { s: target, final, seq });
      };
      if (this.timer) { clearTimeout(this.timer); this.timer = null; }
      if (final || now - this.lastSent >= 60) send();
      else this.timer = setTimeout(send, 60 - (now - this.lastSent));
    },
    // -- keyboard --------------------------------------------------------------------------------
    key(e) {
      const f = e.shiftKey ? 1.25 : 1.05;
      const steps = { ArrowRight: f, ArrowUp: f, ArrowLeft: 1 / f, ArrowDown: 1 / f, PageUp: 2, PageDown: 0.5 };
      let k = null;
      if (e.key in steps) k = this.k * steps[e.key];
      else if (e.key === "Home") k = 1;
      if (k === null) return;
      e.preventDefault();
      const g = this.cfg.gains;
      k = Math.min(Math.max(k, g[0]), g[g.length - 1]);
      this.k = k;
      const seq = ++this.probe.seq;
      this.probe.sent.push({ k, seq, at: performance.now() });
      this.$emit("gain", { k, seq });
    },
    // -- from the server -------------------------------------------------------------------------
    set(data) {
      this.probe.answered = Math.max(this.probe.answered, data.seq || 0);
      this.probe.answeredAt = performance.now();
      if (this.probe.dragging) {  // the server's answer to an earlier point: keep what is under the pointer
        this.probe.k = data.k;
        return;
      }
      this.k = data.k;
      this.poles = data.poles;
      this.probe.k = data.k;
      this.probe.poles = data.poles;
      this.probe.updates += 1;
      this.drawPoles(data.poles);
      this.$refs.svg.setAttribute("aria-valuenow", String(data.k));
      this.announce(data.text);
    },
  },
};
