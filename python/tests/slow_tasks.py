"""Dask worker preload of the fleet tests (`--preload` of `heed fleet worker`, or the config
`distributed.worker.preload` for a local cluster): each recording's analysis on that worker
first sleeps HEED_TEST_TASK_DELAY_S seconds, so that a test can kill a worker, or the fleet run,
while tasks are running. heed itself has no such knob.

It wraps the module's `_heed.analyze_input`, which heed.fleet.analyze_task looks up at each call:
the task function itself reaches the worker pickled by value when the driver runs as
`python -m heed.fleet` (__main__), so wrapping heed.fleet.analyze_task would not take effect."""
import os
import time

import _heed

_analyze_input = getattr(_heed, "_heed_test_unwrapped_analyze_input", _heed.analyze_input)


def analyze_input(*args, **kwargs):
    time.sleep(float(os.environ.get("HEED_TEST_TASK_DELAY_S", "0.5")))
    return _analyze_input(*args, **kwargs)


_heed._heed_test_unwrapped_analyze_input = _analyze_input  # a reloaded preload wraps once
_heed.analyze_input = analyze_input
