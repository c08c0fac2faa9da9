// When the view draws stream data (web/src/view/draw_schedule.js): the throttle while records flow,
// the last update at once at the target, the hold before an expected finish; plain node.
import assert from 'node:assert/strict';
import { dataDrawDue, dataDrawInterval, HOLD_MS } from '../../web/src/view/draw_schedule.js';

let cases = 0;
const due = (over, want, what) => {
  const s = { dirty: true, atTarget: false, t: 10000, lastDataRender: 0, renderCost: 16, finishAt: null, ...over };
  assert.equal(dataDrawDue(s), want, `${what}: ${JSON.stringify(s)}`);
  cases++;
};
// Nothing new: never.
due({ dirty: false }, false, 'no new data');
due({ dirty: false, atTarget: true }, false, 'no new data at the target');
// The throttle: at least 100 ms, and four draw costs, since the last data draw.
due({ lastDataRender: 10000 - 99 }, false, '99 ms after a cheap draw');
due({ lastDataRender: 10000 - 100 }, true, '100 ms after a cheap draw');
due({ renderCost: 700, lastDataRender: 10000 - 2799 }, false, 'under four costs of a 0.7 s draw');
due({ renderCost: 700, lastDataRender: 10000 - 2800 }, true, 'four costs of a 0.7 s draw');
// The same interval is what the worker packs its updates at (the page tells it).
assert.equal(dataDrawInterval(16), 100, 'a cheap draw: 100 ms');
assert.equal(dataDrawInterval(700), 2800, 'a 0.7 s draw: four of them');
cases += 2;
// At the target: at once, throttle or not.
due({ atTarget: true, renderCost: 700, lastDataRender: 10000 - 1 }, true, 'the last update at the target');
// An expected finish: a draw that would still run then is held back...
due({ renderCost: 700, lastDataRender: 0, finishAt: 10000 + 699 }, false, 'would end after the finish');
due({ renderCost: 700, lastDataRender: 0, finishAt: 10000 + 701 }, true, 'ends before the finish');
due({ renderCost: 700, lastDataRender: 0, finishAt: 10000 }, false, 'the finish is now');
// ...for at most HOLD_MS past the estimate (the estimate may be early), then the throttle decides.
due({ renderCost: 700, lastDataRender: 0, finishAt: 10000 - HOLD_MS + 1 }, false, 'just inside the hold');
due({ renderCost: 700, lastDataRender: 0, finishAt: 10000 - HOLD_MS }, true, 'the hold is over');
due({ renderCost: 700, lastDataRender: 10000 - 100, finishAt: 10000 - HOLD_MS }, false, 'the hold is over, the throttle is not');
// No estimate (paused, no rate yet): the throttle alone.
due({ renderCost: 700, lastDataRender: 0, finishAt: null }, true, 'no estimate');
console.log(`web_draw_schedule: ${cases} cases as intended`);
