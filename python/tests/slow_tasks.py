"""Dask worker preload of the fleet tests (`--preload` of `heed fleet worker`, or the config
`distributed.worker.preload` for a local cluster): each heed task first sleeps
HEED_TEST_TASK_DELAY_S seconds, so that a test can kill a worker, or the fleet run, while tasks
are running. heed itself has no such knob."""
import os
import time

import heed.fleet as fleet

_analyze_task = fleet.analyze_task


def analyze_task(*args, **kwargs):
    time.sleep(float(os.environ.get("HEED_TEST_TASK_DELAY_S", "0.5")))
    return _analyze_task(*args, **kwargs)


fleet.analyze_task = analyze_task
