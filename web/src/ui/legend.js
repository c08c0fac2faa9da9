// The colour legend: the map's gradient over the value range with its units, the break (for the
// topography map, 0: the coastline) marked where it falls; and the grey of "no data" when the data
// set has missing cells (view/no_data.js).
import { colormapGradient, COLORMAPS } from '../view/colormaps.js';
import { NO_DATA_CSS } from '../view/no_data.js';
import { formatValue } from './format.js';

const fmt = formatValue;

// clippedLow / clippedHigh: the data reach beyond min / max (a colour range set in the panel), whose
// ticks then read "≤ min" / "≥ max": the end colours stand for everything beyond.
export function drawLegend(element, { name, min, max, units, label, noData = false, clippedLow = false, clippedHigh = false }) {
  const map = COLORMAPS[name];
  const b = Math.min(Math.max(map.breakAt(min, max), min), max);
  const breakPct = (100 * (b - min)) / (max - min || 1);
  element.innerHTML = '';
  const title = document.createElement('div');
  title.className = 'legend-title';
  title.textContent = `${label}${units ? ` (${units})` : ''}`;
  const bar = document.createElement('div');
  bar.className = 'legend-bar';
  bar.style.background = colormapGradient(name, min, max);
  const ticks = document.createElement('div');
  ticks.className = 'legend-ticks';
  const tick = (pct, text) => {
    const s = document.createElement('span');
    s.style.left = `${pct}%`;
    s.textContent = text;
    ticks.appendChild(s);
  };
  tick(0, `${clippedLow ? '≤ ' : ''}${fmt(min)}`);
  if (breakPct > 15 && breakPct < 85) tick(breakPct, fmt(b));
  tick(100, `${clippedHigh ? '≥ ' : ''}${fmt(max)}`);
  element.append(title, bar, ticks);
  if (noData) {
    const note = document.createElement('div');
    note.className = 'legend-nodata';
    const swatch = document.createElement('span');
    swatch.className = 'swatch';
    swatch.style.background = NO_DATA_CSS;
    note.append(swatch, 'no data (missing in the source grid)');
    element.append(note);
  }
}
