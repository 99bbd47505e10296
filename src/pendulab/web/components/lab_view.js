// The live view of a lab session: the rig's animation and the strip charts.
//
// Frames arrive from the server through `frame(f)` (one per published simulation chunk, ~60 Hz);
// the view keeps the latest geometry and a ring buffer per chart, and draws on animation frames,
// so drawing never falls behind the messages and a slow tab loses only pixels, never data order.
// Geometry comes from the plant's own `geometry(x)` on the server (metres, the plant's sign
// conventions), so nothing here re-derives a plant's kinematics.
//
// config (from pendulab.web.view): kind ("cart", "ball", "ball2d", "disc", "furuta", "none"),
// extent [xmin, xmax, ymin, ymax] (m), track {x_max}, plate {half, rb}, draggable, charts [...],
// window (s), scene {id, links: [{object, from, to}], bodies: [{object, at}]} for the 3-D view.

import { niceStep, svg, tickText as fmt } from "svg_kit";

const COLORS = ["#1f5f8b", "#c0392b", "#2e8b57", "#8e44ad", "#d35400", "#16a085", "#7f8c8d", "#2c3e50"];

// -- strip chart --------------------------------------------------------------------------------
class Strip {
  constructor(host, spec, windowS) {
    this.spec = spec;
    this.window = windowS;
    this.cap = Math.ceil(windowS * 130) + 16;
    this.t = new Float64Array(this.cap);
    this.y = spec.series.map(() => new Float64Array(this.cap));
    this.n = 0;
    this.head = 0;
    this.linear = null;
    const box = document.createElement("div");
    box.className = "pl-chart";
    host.appendChild(box);
    this.canvas = document.createElement("canvas");
    this.canvas.setAttribute("role", "img");
    this.canvas.setAttribute("aria-label", spec.title);
    this.canvas.dataset.chart = spec.key;
    box.appendChild(this.canvas);
    this.dirty = true;
  }

  clear() {
    this.n = 0;
    this.head = 0;
    this.linear = null;
    this.dirty = true;
  }

  push(t, values) {
    if (this.n && t < this.last()) this.clear(); // a new run started
    const i = this.head;
    this.t[i] = t;
    for (let s = 0; s < values.length; s++) this.y[s][i] = values[s];
    this.head = (i + 1) % this.cap;
    this.n = Math.min(this.n + 1, this.cap);
    this.dirty = true;
  }

  last() {
    return this.t[(this.head - 1 + this.cap) % this.cap];
  }

  index(k) {
    // k-th oldest sample
    return (this.head - this.n + k + this.cap) % this.cap;
  }

  draw() {
    if (!this.dirty) return;
    this.dirty = false;
    const c = this.canvas;
    const dpr = window.devicePixelRatio || 1;
    const w = c.clientWidth || 400;
    const h = c.clientHeight || 150;
    if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
      c.width = Math.round(w * dpr);
      c.height = Math.round(h * dpr);
    }
    const g = c.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    const L = 58, R = 10, T = 22, B = 26;
    const pw = w - L - R, ph = h - T - B;
    const spec = this.spec;
    const tEnd = this.n ? Math.max(this.last(), this.window) : this.window;
    const t0 = tEnd - this.window;
    // y range from the visible data, the bands' edges and the linear overlay
    let lo = Infinity, hi = -Infinity;
    for (let k = 0; k < this.n; k++) {
      const i = this.index(k);
      if (this.t[i] < t0) continue;
      for (const arr of this.y) {
        const v = arr[i];
        if (Number.isFinite(v)) {
          if (v < lo) lo = v;
          if (v > hi) hi = v;
        }
      }
    }
    if (this.linear) {
      for (let k = 0; k < this.linear.t.length; k++) {
        if (this.linear.t[k] < t0) continue;
        for (const arr of this.linear.y) {
          const v = arr[k];
          if (Number.isFinite(v)) {
            if (v < lo) lo = v;
            if (v > hi) hi = v;
          }
        }
      }
    }
    for (const b of spec.bands || []) {
      for (const e of [b.lo, b.hi]) {
        if (e !== null && Number.isFinite(e)) {
          lo = Math.min(lo, e);
          hi = Math.max(hi, e);
        }
      }
    }
    if (!Number.isFinite(lo)) { lo = -1; hi = 1; }
    if (hi - lo < 1e-9) { const m = Math.abs(hi) || 1; lo -= 0.1 * m; hi += 0.1 * m; }
    const pad = 0.08 * (hi - lo);
    lo -= pad; hi += pad;
    const X = (t) => L + ((t - t0) / this.window) * pw;
    const Y = (v) => T + (1 - (v - lo) / (hi - lo)) * ph;
    // bands: limit = outside [lo, hi] is forbidden (shaded), sat = beyond ±limit the actuator clips
    for (const b of spec.bands || []) {
      g.fillStyle = b.kind === "saturation" ? "rgba(230, 126, 34, 0.16)" : "rgba(192, 57, 43, 0.12)";
      if (b.hi !== null && b.hi < hi) g.fillRect(L, T, pw, Y(b.hi) - T);
      if (b.lo !== null && b.lo > lo) g.fillRect(L, Y(b.lo), pw, T + ph - Y(b.lo));
      g.strokeStyle = b.kind === "saturation" ? "rgba(211, 84, 0, 0.7)" : "rgba(192, 57, 43, 0.7)";
      g.setLineDash([4, 3]);
      g.lineWidth = 1;
      for (const e of [b.lo, b.hi]) {
        if (e === null || e < lo || e > hi) continue;
        g.beginPath(); g.moveTo(L, Y(e)); g.lineTo(L + pw, Y(e)); g.stroke();
      }
      g.setLineDash([]);
    }
    // axes and grid
    g.font = "11px system-ui, sans-serif";
    g.fillStyle = "#444";
    g.strokeStyle = "#e3e6ea";
    g.lineWidth = 1;
    const ys = niceStep(hi - lo, 4);
    g.textAlign = "right"; g.textBaseline = "middle";
    for (let v = Math.ceil(lo / ys) * ys; v <= hi; v += ys) {
      g.beginPath(); g.moveTo(L, Y(v)); g.lineTo(L + pw, Y(v)); g.stroke();
      g.fillText(fmt(v, ys), L - 5, Y(v));
    }
    const ts = niceStep(this.window, 5);
    g.textAlign = "center"; g.textBaseline = "top";
    for (let v = Math.ceil(t0 / ts) * ts; v <= tEnd + 1e-9; v += ts) {
      if (v < 0) continue;
      g.beginPath(); g.moveTo(X(v), T); g.lineTo(X(v), T + ph); g.stroke();
      g.fillText(fmt(v, ts), X(v), T + ph + 4);
    }
    g.strokeStyle = "#9aa3ad";
    g.strokeRect(L, T, pw, ph);
    g.textAlign = "right";
    g.fillText("t [s]", L + pw, T + ph + 14);
    g.save();
    g.translate(12, T + ph / 2); g.rotate(-Math.PI / 2);
    g.textAlign = "center"; g.textBaseline = "middle";
    g.fillText(`${spec.quantity} [${spec.unit}]`, 0, 0);
    g.restore();
    g.textAlign = "left"; g.textBaseline = "alphabetic";
    g.font = "600 12px system-ui, sans-serif";
    g.fillStyle = "#222";
    g.fillText(spec.title, L, 14);
    // legend: on the title's line when it fits, else under it
    const titleEnd = L + g.measureText(spec.title).width + 16;
    g.font = "11px system-ui, sans-serif";
    let lx = L + pw;
    const items = spec.series.map((s, i) => ({ label: s.label, color: s.color || COLORS[i % COLORS.length], dash: s.dash }));
    if (this.linear) items.push({ label: "linear model", color: "#e67e22", dash: true });
    g.textAlign = "right";
    const legendWidth = items.reduce((a, it) => a + g.measureText(it.label).width + 30, 0);
    const ly = L + pw - legendWidth < titleEnd ? 30 : 14;
    if (ly > 14) { g.fillStyle = "rgba(255,255,255,0.85)"; g.fillRect(L + pw - legendWidth, ly - 10, legendWidth, 14); }
    for (let i = items.length - 1; i >= 0; i--) {
      const it = items[i];
      const tw = g.measureText(it.label).width;
      g.fillStyle = "#333";
      g.fillText(it.label, lx, ly);
      lx -= tw + 4;
      g.strokeStyle = it.color; g.lineWidth = 2;
      g.setLineDash(it.dash ? [5, 3] : []);
      g.beginPath(); g.moveTo(lx - 16, ly - 4); g.lineTo(lx, ly - 4); g.stroke();
      g.setLineDash([]);
      lx -= 26;
    }
    // data
    g.save();
    g.beginPath(); g.rect(L, T, pw, ph); g.clip();
    spec.series.forEach((s, si) => {
      g.strokeStyle = s.color || COLORS[si % COLORS.length];
      g.lineWidth = s.dash ? 1.5 : 2;
      g.setLineDash(s.dash ? [6, 4] : []);
      g.beginPath();
      let started = false;
      for (let k = 0; k < this.n; k++) {
        const i = this.index(k);
        if (this.t[i] < t0 - 0.1) continue;
        const v = this.y[si][i];
        if (!Number.isFinite(v)) { started = false; continue; }
        if (!started) { g.moveTo(X(this.t[i]), Y(v)); started = true; } else g.lineTo(X(this.t[i]), Y(v));
      }
      g.stroke();
    });
    // the linear model last, so that it shows where it lies on the nonlinear response
    if (this.linear) {
      g.strokeStyle = "#e67e22"; g.lineWidth = 1.5; g.setLineDash([5, 3]);
      for (const arr of this.linear.y) {
        g.beginPath();
        let started = false;
        for (let k = 0; k < this.linear.t.length; k++) {
          const tt = this.linear.t[k];
          if (tt < t0 - 0.1) continue;
          const v = arr[k];
          if (!Number.isFinite(v)) { started = false; continue; }
          if (!started) { g.moveTo(X(tt), Y(v)); started = true; } else g.lineTo(X(tt), Y(v));
        }
        g.stroke();
      }
      g.setLineDash([]);
    }
    g.setLineDash([]);
    g.restore();
  }
}

// -- animations ---------------------------------------------------------------------------------
function pt(g, name) {
  const p = g[name];
  return p ? p : null;
}

class CartView {
  // a cart on its track, with 0, 1 or 2 pendulum links
  constructor(root, cfg, emit) {
    const [x0, x1, y0, y1] = cfg.extent;
    this.cfg = cfg;
    this.svg = svg("svg", { viewBox: `${x0} ${-y1} ${x1 - x0} ${y1 - y0}`, class: "pl-svg", "data-view": "cart" }, root);
    const s = this.svg;
    const ground = svg("g", {}, s);
    const xm = cfg.track.x_max;
    const tr = cfg.track.half;
    svg("rect", { x: -tr, y: 0.028, width: 2 * tr, height: 0.012, fill: "#b9c2cc", rx: 0.004 }, ground);
    if (xm) {
      for (const side of [-1, 1]) {
        svg("rect", {
          x: side > 0 ? xm : -tr, y: -0.02, width: tr - xm, height: 0.06, fill: "rgba(192,57,43,0.14)",
        }, ground);
        svg("line", { x1: side * xm, y1: -0.03, x2: side * xm, y2: 0.05, stroke: "#c0392b", "stroke-width": 0.004 }, ground);
      }
      const lab = svg("text", { x: xm, y: 0.08, "font-size": 0.028, fill: "#c0392b", "text-anchor": "middle" }, ground);
      lab.textContent = `${xm} m`;
      const lab2 = svg("text", { x: -xm, y: 0.08, "font-size": 0.028, fill: "#c0392b", "text-anchor": "middle" }, ground);
      lab2.textContent = `−${xm} m`;
    }
    this.ref = svg("path", { d: "", fill: "#1f5f8b", opacity: 0.8 }, s);
    this.cart = svg("rect", { width: 0.1, height: 0.05, x: -0.05, y: -0.025, rx: 0.008, fill: "#2c3e50" }, s);
    this.links = [];
    for (let i = 0; i < cfg.links.length; i++) {
      this.links.push(svg("line", { stroke: i ? "#d35400" : "#c0392b", "stroke-width": 0.012, "stroke-linecap": "round" }, s));
    }
    this.bobs = cfg.links.map(() => svg("circle", { r: 0.016, fill: "#c0392b", "data-body": "tip" }, s));
    this.spring = svg("line", { stroke: "#1f5f8b", "stroke-width": 0.005, "stroke-dasharray": "0.012 0.008", visibility: "hidden" }, s);
    if (cfg.draggable && this.bobs.length) {
      const bob = this.bobs[this.bobs.length - 1];
      bob.setAttribute("r", 0.024);
      bob.style.cursor = "grab";
      bob.setAttribute("data-drag", "tip");
      const toWorld = (ev) => {
        const p = this.svg.createSVGPoint();
        p.x = ev.clientX; p.y = ev.clientY;
        const q = p.matrixTransform(this.svg.getScreenCTM().inverse());
        return [q.x, -q.y];
      };
      bob.addEventListener("pointerdown", (ev) => {
        ev.preventDefault();
        bob.setPointerCapture(ev.pointerId);
        this.dragging = toWorld(ev);
        this.spring.setAttribute("visibility", "visible");
      });
      bob.addEventListener("pointermove", (ev) => {
        if (this.dragging) this.dragging = toWorld(ev);
      });
      const end = (ev) => {
        if (!this.dragging) return;
        const to = toWorld(ev);
        this.dragging = null;
        this.spring.setAttribute("visibility", "hidden");
        emit("drag", { to: [to[0], to[1]] });
      };
      bob.addEventListener("pointerup", end);
      bob.addEventListener("pointercancel", () => { this.dragging = null; this.spring.setAttribute("visibility", "hidden"); });
    }
  }

  draw(g, r) {
    const cart = pt(g, "cart");
    if (!cart) return;
    this.cart.setAttribute("x", cart[0] - 0.05);
    this.cart.setAttribute("y", -cart[1] - 0.025);
    const chain = ["pivot", "joint", "tip"].map((n) => pt(g, n)).filter((p) => p);
    for (let i = 0; i < this.links.length && i + 1 < chain.length; i++) {
      const a = chain[i], b = chain[i + 1];
      this.links[i].setAttribute("x1", a[0]); this.links[i].setAttribute("y1", -a[1]);
      this.links[i].setAttribute("x2", b[0]); this.links[i].setAttribute("y2", -b[1]);
      this.bobs[i].setAttribute("cx", b[0]); this.bobs[i].setAttribute("cy", -b[1]);
    }
    if (this.dragging && chain.length > 1) {
      const tip = chain[chain.length - 1];
      this.spring.setAttribute("x1", tip[0]); this.spring.setAttribute("y1", -tip[1]);
      this.spring.setAttribute("x2", this.dragging[0]); this.spring.setAttribute("y2", -this.dragging[1]);
    }
    if (r !== null && r !== undefined && Number.isFinite(r)) {
      this.ref.setAttribute("d", `M ${r} 0.045 l -0.015 0.03 l 0.03 0 z`);
    } else this.ref.setAttribute("d", "");
  }
}

class BallView {
  // the ball balancer: a side view of one axis (plate, ball, servo arm) and a top view of the plate
  constructor(root, cfg) {
    this.cfg = cfg;
    const half = cfg.plate.half;
    const wrap = document.createElement("div");
    wrap.className = "pl-ballviews";
    root.appendChild(wrap);
    const side = svg("svg", { viewBox: `${-half * 1.35} ${-half * 0.7} ${half * 2.7} ${half * 1.2}`, class: "pl-svg", "data-view": "side" }, wrap);
    const top = svg("svg", { viewBox: `${-half * 1.2} ${-half * 1.2} ${half * 2.4} ${half * 2.4}`, class: "pl-svg pl-top", "data-view": "top" }, wrap);
    this.sideViews = [];
    const axes = cfg.kind === "ball2d" ? ["x", "y"] : ["x"];
    if (cfg.kind === "ball2d") {
      side.remove();
      for (const ax of axes) {
        const sv = svg("svg", { viewBox: `${-half * 1.35} ${-half * 0.45} ${half * 2.7} ${half * 0.8}`, class: "pl-svg pl-half", "data-view": `side-${ax}` }, wrap);
        this.sideViews.push(this.makeSide(sv, half, `${ax} axis`, false));
      }
    } else {
      this.sideViews.push(this.makeSide(side, half, "side view", true));
    }
    svg("rect", { x: -half, y: -half, width: 2 * half, height: 2 * half, fill: "#eef1f4", stroke: "#9aa3ad", "stroke-width": half * 0.012 }, top);
    svg("line", { x1: -half, y1: 0, x2: half, y2: 0, stroke: "#d5dae0", "stroke-width": half * 0.008 }, top);
    svg("line", { x1: 0, y1: -half, x2: 0, y2: half, stroke: "#d5dae0", "stroke-width": half * 0.008 }, top);
    const tl = svg("text", { x: -half, y: -half * 1.06, "font-size": half * 0.07, fill: "#52606d" }, top);
    tl.textContent = "top view";
    this.topRef = svg("circle", { r: cfg.plate.rb * 1.3, fill: "none", stroke: "#1f5f8b", "stroke-width": half * 0.012, "stroke-dasharray": `${half * 0.03} ${half * 0.02}` }, top);
    this.topBall = svg("circle", { r: cfg.plate.rb, fill: "#c0392b" }, top);
  }

  makeSide(s, half, label, withServo) {
    const v = {};
    const t = svg("text", { x: -half * 1.3, y: -half * 0.55, "font-size": half * 0.06, fill: "#52606d" }, s);
    t.textContent = label;
    v.plate = svg("line", { stroke: "#2c3e50", "stroke-width": half * 0.03, "stroke-linecap": "round" }, s);
    svg("path", { d: `M 0 ${half * 0.02} l ${-half * 0.05} ${half * 0.12} l ${half * 0.1} 0 z`, fill: "#7f8c8d" }, s);
    v.ball = svg("circle", { r: this.cfg.plate.rb, fill: "#c0392b" }, s);
    if (withServo) {
      v.arm = svg("line", { stroke: "#d35400", "stroke-width": half * 0.02, "stroke-linecap": "round" }, s);
      v.servo = svg("circle", { r: half * 0.03, fill: "#7f8c8d" }, s);
    }
    return v;
  }

  draw(g, r) {
    const half = this.cfg.plate.half;
    if (this.cfg.kind === "ball2d") {
      const b = g.ball, tilt = g.tilt;
      if (!b) return;
      for (let k = 0; k < 2; k++) {
        const v = this.sideViews[k];
        const beta = tilt[k];
        const c = Math.cos(beta), s = Math.sin(beta);
        v.plate.setAttribute("x1", -half * c); v.plate.setAttribute("y1", half * s);
        v.plate.setAttribute("x2", half * c); v.plate.setAttribute("y2", -half * s);
        const d = b[k], rb = this.cfg.plate.rb;
        v.ball.setAttribute("cx", d * c - rb * s); v.ball.setAttribute("cy", -(d * s + rb * c) - half * 0.015);
      }
      this.topBall.setAttribute("cx", b[0]); this.topBall.setAttribute("cy", -b[1]);
      this.setTopRef(r);
      return;
    }
    const v = this.sideViews[0];
    const pl = g.plate_left, pr = g.plate_right, ball = g.ball;
    if (!pl) return;
    v.plate.setAttribute("x1", pl[0]); v.plate.setAttribute("y1", -pl[1]);
    v.plate.setAttribute("x2", pr[0]); v.plate.setAttribute("y2", -pr[1]);
    v.ball.setAttribute("cx", ball[0]); v.ball.setAttribute("cy", -ball[1] - half * 0.015);
    v.arm.setAttribute("x1", g.servo[0]); v.arm.setAttribute("y1", -g.servo[1]);
    v.arm.setAttribute("x2", g.arm_tip[0]); v.arm.setAttribute("y2", -g.arm_tip[1]);
    v.servo.setAttribute("cx", g.servo[0]); v.servo.setAttribute("cy", -g.servo[1]);
    this.topBall.setAttribute("cx", ball[0]);
    this.topBall.setAttribute("cy", 0);
    this.setTopRef(r);
  }

  setTopRef(r) {
    if (r && r.length) {
      this.topRef.setAttribute("visibility", "visible");
      this.topRef.setAttribute("cx", r[0] ?? 0);
      this.topRef.setAttribute("cy", -(r[1] ?? 0));
    } else this.topRef.setAttribute("visibility", "hidden");
  }
}

class DiscView {
  // the DC motor's load disc, turning with θ; the reference angle as a tick on the rim
  constructor(root) {
    this.svg = svg("svg", { viewBox: "-1.3 -1.3 2.6 2.6", class: "pl-svg", "data-view": "disc" }, root);
    const s = this.svg;
    svg("circle", { r: 1.0, fill: "#eef1f4", stroke: "#2c3e50", "stroke-width": 0.04 }, s);
    for (let k = 0; k < 12; k++) {
      const a = (k * Math.PI) / 6;
      svg("line", { x1: 1.02 * Math.cos(a), y1: -1.02 * Math.sin(a), x2: 1.12 * Math.cos(a), y2: -1.12 * Math.sin(a), stroke: "#9aa3ad", "stroke-width": 0.02 }, s);
    }
    this.marker = svg("line", { x1: 0, y1: 0, x2: 1, y2: 0, stroke: "#c0392b", "stroke-width": 0.08, "stroke-linecap": "round" }, s);
    svg("circle", { r: 0.08, fill: "#2c3e50" }, s);
    this.ref = svg("path", { d: "", fill: "#1f5f8b" }, s);
  }

  draw(g, r) {
    const m = g.load_marker;
    if (!m) return;
    this.marker.setAttribute("x2", m[0]);
    this.marker.setAttribute("y2", -m[1]);
    if (r !== null && r !== undefined && Number.isFinite(r)) {
      const c = Math.cos(r), s = Math.sin(r);
      this.ref.setAttribute("d", `M ${1.15 * c} ${-1.15 * s} L ${1.28 * c - 0.07 * s} ${-(1.28 * s + 0.07 * c)} L ${1.28 * c + 0.07 * s} ${-(1.28 * s - 0.07 * c)} Z`);
    } else this.ref.setAttribute("d", "");
  }
}

class SceneView {
  // the Furuta pendulum in the NiceGUI 3-D scene: each link is a group whose +z axis is pointed
  // from one geometry point to the next (three.js lookAt), each body is moved to its point
  constructor(cfg) {
    this.cfg = cfg;
  }

  objects() {
    const scene = getElement(this.cfg.scene.id);
    if (!scene || !scene.objects) return null;
    return scene.objects;
  }

  draw(g) {
    const objs = this.objects();
    if (!objs) return;
    for (const l of this.cfg.scene.links) {
      const o = objs.get(l.object);
      const a = g[l.from], b = g[l.to];
      if (!o || !o.mesh || !a || !b) continue;
      o.mesh.position.set(a[0], a[1], a[2]);
      o.mesh.lookAt(b[0], b[1], b[2]);
    }
    for (const bd of this.cfg.scene.bodies) {
      const o = objs.get(bd.object);
      const p = g[bd.at];
      if (o && o.mesh && p) o.mesh.position.set(p[0], p[1], p[2]);
    }
  }
}

export default {
  template: `
    <div class="pl-labview">
      <div class="pl-anim" ref="anim"><slot></slot>
        <div class="pl-hud" ref="hud"></div>
      </div>
      <div class="pl-charts" ref="charts"></div>
    </div>`,
  props: {
    config: Object,
  },
  mounted() {
    const cfg = this.config;
    this.latest = null;
    this.count = 0;
    this.charts = (cfg.charts || []).map((spec) => new Strip(this.$refs.charts, spec, cfg.window || 10));
    const emit = (name, data) => this.$emit(name, data);
    if (cfg.kind === "cart") this.anim = new CartView(this.$refs.anim, cfg, emit);
    else if (cfg.kind === "ball" || cfg.kind === "ball2d") this.anim = new BallView(this.$refs.anim, cfg);
    else if (cfg.kind === "disc") this.anim = new DiscView(this.$refs.anim);
    else if (cfg.kind === "furuta") this.anim = new SceneView(cfg);
    else this.anim = null;
    // what tests and the benchmark read: frames received, the latest frame, a latency probe
    this.probe = {
      frames: 0, last: null, mark: null, latencies: [], firstFrameAt: null, config: cfg, prevAt: null, maxGap: 0,
    };
    window.pendulabLab = this.probe;
    this.drawing = true;
    let tick = 0;
    const loop = () => {
      if (!this.drawing) return;
      requestAnimationFrame(loop);
      const f = this.latest;
      if (f && f !== this.drawn) {
        this.drawn = f;
        if (this.anim) this.anim.draw(f.g || {}, this.refForAnim(f));
        if (this.config.hud !== false) this.$refs.hud.textContent = this.hud(f);
      }
      // charts at half the display rate: enough for the eye, half the cost
      if (tick++ % 2 === 0) for (const c of this.charts) c.draw();
    };
    requestAnimationFrame(loop);
  },
  unmounted() {
    this.drawing = false;
  },
  methods: {
    refForAnim(f) {
      const a = this.config.anim_ref;
      if (!a || !f.r) return null;
      if (this.config.kind === "ball" || this.config.kind === "ball2d") {
        return a.every((j) => j === null) ? null : a.map((j) => (j === null ? 0 : f.r[j]));
      }
      return a[0] === null ? null : f.r[a[0]];
    },
    hud(f) {
      const rate = Number.isFinite(f.rate) ? `${f.rate.toFixed(2)}× real time` : "—";
      return `t = ${f.t.toFixed(2)} s   ${rate}`;
    },
    value(f, src) {
      const [block, i] = src;
      const arr = f[block];
      return arr && i < arr.length ? arr[i] * (src[2] ?? 1) : NaN;
    },
    frame(f) {
      const now = performance.now();
      if (this.probe.prevAt !== null) this.probe.maxGap = Math.max(this.probe.maxGap, now - this.probe.prevAt);
      this.probe.prevAt = now;
      this.probe.frames += 1;
      this.probe.last = f;
      if (this.probe.firstFrameAt === null) this.probe.firstFrameAt = performance.now();
      const m = this.probe.mark;
      if (m && f.na > m.na) {
        this.probe.latencies.push(performance.now() - m.at);
        this.probe.mark = null;
      }
      this.latest = f;
      for (const c of this.charts) c.push(f.t, c.spec.series.map((s) => this.value(f, s.src)));
    },
    clear() {
      for (const c of this.charts) c.clear();
    },
    linear(data) {
      // the linear model's response: t and, per chart, one array per overlaid series
      this.probe.linear = data;
      for (let k = 0; k < this.charts.length; k++) {
        const ys = data.charts[k];
        this.charts[k].linear = ys && ys.length ? { t: data.t, y: ys } : null;
        this.charts[k].dirty = true;
      }
    },
  },
};
