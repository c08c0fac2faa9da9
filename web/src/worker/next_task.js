// Runs `task` as a task of its own, once, however often it is asked for before it runs: what a
// worker's time-sliced loop calls to go on after the messages that arrived meanwhile. Posted to a
// MessageChannel rather than setTimeout(0): the browser clamps nested timeouts to 4 ms, which idled
// the worker 4 ms after every slice.
export function taskScheduler(task) {
  const channel = new MessageChannel();
  let scheduled = false;
  channel.port1.onmessage = () => {
    scheduled = false;
    task();
  };
  return () => {
    if (scheduled) return;
    scheduled = true;
    channel.port2.postMessage(null);
  };
}
