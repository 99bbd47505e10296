// What the lab's SVG views share (lab_view.js, root_locus.js): creating SVG elements and the ticks
// of an axis. Loaded as the library "svg_kit" (components/__init__.py lists it as a dependency).

export const SVGNS = "http://www.w3.org/2000/svg";

// An SVG element with its attributes, appended to parent (if given).
export function svg(tag, attrs, parent) {
  const el = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs || {})) el.setAttribute(k, v);
  if (parent) parent.appendChild(el);
  return el;
}

// A tick spacing of 1, 2 or 5 × 10^k giving about n ticks over span.
export function niceStep(span, n) {
  const raw = span / Math.max(n, 1);
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const f = raw / mag;
  return (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * mag;
}

// A tick value with as many decimals as its step needs (at most 6).
export function tickText(v, step) {
  const d = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
  return v.toFixed(Math.min(d, 6));
}
