// Counts as the page shows them: digits grouped in threes with commas (1,310,720).
// Not Number.prototype.toLocaleString: its first call in a page sets up ICU's number formatting,
// 18-27 ms of the main thread on this VM at every page load, and the first one came in the middle of
// start-up (the data set picker's label), ahead of the base mesh's first frame.
export function formatCount(n) {
  return String(Math.round(n)).replace(/\B(?=(\d{3})+(?!\d))/g, ',');
}

// A value for the legend's ticks and the colour range's placeholders: four significant digits,
// exponents for the very large and the very small (-10376, 0.0123, 1.23e+05).
export function formatValue(x) {
  return Math.abs(x) >= 1e4 || (Math.abs(x) < 1e-2 && x !== 0) ? x.toExponential(2) : (+x.toPrecision(4)).toString();
}
