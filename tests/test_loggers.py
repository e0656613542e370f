"""The run logger's resume: what a resumed run's logs show for the steps the killed run had logged past its
checkpoint (pipeline/training/loggers.py)."""

from __future__ import annotations

import pytest

from pipeline.training.loggers import RunLogger


def test_a_resumed_tensorboard_log_shows_each_step_once_with_the_resumed_values(tmp_path):
    # torchrl 0.15's TensorboardLogger opens its SummaryWriter without purge_step (record/loggers/tensorboard.py):
    # TensorBoard would then show steps 6-10 twice, the killed run's values beside the resumed run's.
    # ResumedTensorboardLogger passes purge_step=resume_step + 1, which tells TensorBoard's reader to drop them.
    pytest.importorskip("tensorboard", reason="logger=tensorboard needs tensorboard (pip install tensorboard)")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    killed = RunLogger("tensorboard", tmp_path, exp_name="run")
    for step in range(1, 11):  # checkpoint at step 5, killed after step 10
        killed.log_scalars({"loss": float(step)}, step)
    killed.logger.experiment.close()
    resumed = RunLogger("tensorboard", tmp_path, exp_name="run", resume_step=5)
    for step in range(6, 11):
        resumed.log_scalars({"loss": 100.0 + step}, step)
    resumed.logger.experiment.close()

    events = EventAccumulator(str(tmp_path / "tb_logs" / "run"))  # what TensorBoard reads
    events.Reload()
    shown = [(e.step, e.value) for e in events.Scalars("loss")]
    assert shown == [(s, float(s)) for s in range(1, 6)] + [(s, 100.0 + s) for s in range(6, 11)]
