// The progress panel: vertices received of n, bytes, records per second, the relative L2 error at
// the current vertex count (from the metadata's error curve), and the error-vs-vertices curve
// (SVG, log-log) with the current position and the target marked.
import { errorAt } from '../error_curve.js';
import { formatCount } from './format.js';

const SVG = 'http://www.w3.org/2000/svg';
const W = 260, H = 130, PAD = { l: 38, r: 8, t: 8, b: 22 };

const el = (name, attrs = {}) => {
  const e = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  return e;
};
const bytesText = (b) => (b > 1e6 ? `${(b / 1e6).toFixed(2)} MB` : `${(b / 1e3).toFixed(1)} kB`);

export class ProgressPanel {
  constructor(fields, svg) {
    this.fields = fields;  // {vertices, bytes, rate, error, state}: elements
    this.svg = svg;
    this.curve = [];
  }

  setDataset({ n, m, curve }) {
    this.n = n;
    this.m = m;
    this.curve = [...(curve ?? [])].filter((p) => p.relative_l2 > 0).sort((a, b) => a.vertices - b.vertices);
    this.drawCurve();
  }

  // Log-log scales over the curve's extent.
  scales() {
    const xs = this.curve.map((p) => p.vertices), ys = this.curve.map((p) => p.relative_l2);
    const [x0, x1] = [Math.log10(Math.min(this.m, ...xs)), Math.log10(Math.max(this.n, ...xs))];
    const [y0, y1] = [Math.log10(Math.min(...ys)), Math.log10(Math.max(...ys))];
    return {
      x: (v) => PAD.l + ((Math.log10(v) - x0) / (x1 - x0 || 1)) * (W - PAD.l - PAD.r),
      y: (e) => H - PAD.b - ((Math.log10(e) - y0) / (y1 - y0 || 1)) * (H - PAD.t - PAD.b),
      y0, y1,
    };
  }

  drawCurve() {
    const svg = this.svg;
    svg.replaceChildren();
    svg.setAttribute('viewBox', `0 0 ${W} ${H}`);
    if (this.curve.length < 2) return;
    const s = this.scales();
    svg.append(el('rect', { x: PAD.l, y: PAD.t, width: W - PAD.l - PAD.r, height: H - PAD.t - PAD.b, class: 'plot-bg' }));
    const points = this.curve.map((p) => `${s.x(p.vertices).toFixed(1)},${s.y(p.relative_l2).toFixed(1)}`).join(' ');
    svg.append(el('polyline', { points, class: 'curve' }));
    const label = (x, y, text, anchor = 'middle') => {
      const t = el('text', { x, y, 'text-anchor': anchor, class: 'axis' });
      t.textContent = text;
      svg.append(t);
    };
    label(PAD.l, H - 6, formatCount(this.m), 'start');
    label(W - PAD.r, H - 6, formatCount(this.n), 'end');
    label((W + PAD.l) / 2, H - 6, 'vertices');
    label(PAD.l - 3, PAD.t + 8, (10 ** s.y1).toExponential(0), 'end');
    label(PAD.l - 3, H - PAD.b, (10 ** s.y0).toExponential(0), 'end');
    this.targetLine = el('line', { class: 'target-mark', y1: PAD.t, y2: H - PAD.b });
    this.marker = el('circle', { r: 4, class: 'current-mark' });
    svg.append(this.targetLine, this.marker);
  }

  update(st) {
    const f = this.fields;
    f.vertices.textContent = `${formatCount(st.vertices)} / ${formatCount(this.n)}`;
    f.bytes.textContent = bytesText(st.bytes);
    f.rate.textContent = `${formatCount(st.recordsPerSecond)} /s (decoder ${formatCount(st.decodeRecordsPerSecond)} /s)`;
    const e = st.complete ? 0 : errorAt(this.curve, st.vertices);
    this.error = e;
    f.error.textContent = e == null ? '–' : st.complete ? '0 (complete)' : e.toExponential(3);
    f.target.textContent = formatCount(st.targetVertices);
    if (this.marker && this.curve.length >= 2) {
      const s = this.scales();
      const shown = errorAt(this.curve, st.vertices);
      this.marker.setAttribute('cx', s.x(Math.max(st.vertices, this.m)));
      this.marker.setAttribute('cy', s.y(shown));
      const tx = s.x(Math.max(st.targetVertices, this.m));
      this.targetLine.setAttribute('x1', tx);
      this.targetLine.setAttribute('x2', tx);
    }
  }
}
