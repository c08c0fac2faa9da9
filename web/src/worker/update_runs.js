// Packs what lg_sync reported as changed into transferable slices for the main thread, which copies
// each into its BufferAttribute and registers it as an update range. A batch of records touches
// values all over the array (every stencil vertex), so the runs are first merged down to at most
// `maxRuns`, closing the smallest gaps first: a few extra bytes per upload instead of thousands of
// bufferSubData calls.
// Update ranges per attribute per update (the worker's, and its test's).
export const MAX_UPDATE_RUNS = 96;

export function mergeRuns(runs, maxRuns) {
  if (runs.length <= maxRuns) return runs;
  const gaps = [];
  for (let i = 1; i < runs.length; ++i) gaps.push(runs[i][0] - (runs[i - 1][0] + runs[i - 1][1]));
  const threshold = [...gaps].sort((a, b) => b - a)[maxRuns - 1];
  const merged = [runs[0].slice()];
  for (let i = 1; i < runs.length; ++i) {
    const last = merged[merged.length - 1];
    if (gaps[i - 1] <= threshold) last[1] = runs[i][0] + runs[i][1] - last[0];
    else merged.push(runs[i].slice());
  }
  return merged;
}

// runs: [[first, count]] in items; source: a typed array view with `itemSize` entries per item.
// Returns { ranges: [{first, data}], transfer: [ArrayBuffer] } with first and data in items.
export function sliceRuns(runs, source, itemSize, maxRuns) {
  const ranges = mergeRuns(runs, maxRuns).map(([first, count]) => ({
    first,
    data: source.slice(first * itemSize, (first + count) * itemSize),
  }));
  return { ranges, transfer: ranges.map((r) => r.data.buffer) };
}
