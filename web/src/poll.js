// Polling that never overlaps itself: the next call is scheduled only once
// the previous one has settled (resolved or thrown), `interval_ms` after it,
// so a slow atlas is asked at most once at a time however long it takes
// (setInterval would stack calls behind a slow answer). `schedule` and
// `cancel` are setTimeout and clearTimeout unless a test gives its own.
//
//   const poller = startPolling(async () => { ... }, 3000);
//   poller.stop();

export function startPolling(
  fn,
  interval_ms,
  { schedule = setTimeout, cancel = clearTimeout, onError = () => {} } = {},
) {
  let timer = null;
  let stopped = false;
  const state = { running: false, calls: 0 };

  const tick = async () => {
    timer = null;
    if (stopped) return;
    state.running = true;
    ++state.calls;
    try {
      await fn();
    } catch (err) {
      onError(err);
    } finally {
      state.running = false;
    }
    if (!stopped) timer = schedule(tick, interval_ms);
  };

  timer = schedule(tick, interval_ms);
  return {
    state,
    stop() {
      stopped = true;
      if (timer !== null) cancel(timer);
      timer = null;
    },
  };
}
