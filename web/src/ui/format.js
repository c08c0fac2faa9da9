// Counts as the page shows them: digits grouped in threes with commas (1,310,720).
// Not Number.prototype.toLocaleString: its first call in a page sets up ICU's number formatting,
// 18-27 ms of the main thread on this VM at every page load, and the first one came in the middle of
// start-up (the data set picker's label), ahead of the base mesh's first frame.
export function formatCount(n) {
  return String(Math.round(n)).replace(/\B(?=(\d{3})+(?!\d))/g, ',');
}
