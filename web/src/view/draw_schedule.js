// When the view draws new stream data (the camera and settings draw at once, whatever this says).
// On a software rasterizer a draw of the full level-8 globe takes 0.6-0.8 s of the CPU the decoder
// needs, so while records flow the data is drawn at most once per four draw costs (and not more
// than ten times a second): a refinement drawn ten times a second looks the same as one drawn
// sixty times. Two exceptions, both about the end of a refinement:
// - at the target nothing decodes any more: the last update is drawn at once (it used to wait for
//   the throttle, 1.1-1.3 s after the stream was complete at level 8);
// - a draw that would still be running when the target is expected (`finishAt`) is not started,
//   so that the final update does not wait behind it; held back for at most HOLD_MS past the
//   estimate, in case the estimate was early.
export const HOLD_MS = 250;

// The least time between two data draws while records flow, for a draw that costs renderCost ms.
// The worker is told it (the view's dataDrawInterval): it packs the changes for the GPU at that
// pace, not faster, since the updates in between would only be merged before the next draw.
export function dataDrawInterval(renderCost) {
  return Math.max(100, 4 * renderCost);
}

// t: this frame's time; lastDataRender: when data was last drawn; renderCost: a draw's cost (ms);
// finishAt: when the target is expected (null: unknown, paused or reached); atTarget: the worker
// holds its target. All times in performance.now() milliseconds.
export function dataDrawDue({ dirty, atTarget, t, lastDataRender, renderCost, finishAt }) {
  if (!dirty) return false;
  if (atTarget) return true;
  const finishing = finishAt != null && t < finishAt + HOLD_MS && t + renderCost > finishAt;
  return !finishing && t - lastDataRender >= dataDrawInterval(renderCost);
}
