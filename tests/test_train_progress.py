"""The main job's progress bar counts toward the stop the loop will make, so that its ETA is the run's."""

from pipeline.training.episodes import EpisodeTracker
from pipeline.training.loop_state import LoopState
from pipeline.training.run_config import TrainSettings
from pipeline.training.train import frames_to_go


def test_frames_to_go_by_hand():
    s = TrainSettings()  # min_frames 30 000, a streak of 50, the 1 500-episode cap
    early = EpisodeTracker(episodes=50, streak=0)
    # 5 % in: 28 500 frames to min_frames, then 50 episodes of 20 steps; the episode cap (1 450 × 20 = 29 000) is
    # nearer, so it is the estimate.
    assert frames_to_go(s, LoopState(frames=1_500, tracker=early), 20.0) == 29_000
    assert frames_to_go(s, LoopState(frames=1_500, tracker=early), 25.0) == 28_500 + 50 * 25  # the cap: 36 250 away
    assert frames_to_go(s, LoopState(frames=1_500, tracker=early), 10.0) == 1_450 * 10  # short episodes: the cap
    # Past min_frames with 30 in a row: 20 more episodes of 10 steps.
    assert frames_to_go(s, LoopState(frames=31_000, tracker=EpisodeTracker(episodes=900, streak=30)), 10.0) == 200
    # A frame cap nearer than either.
    capped = TrainSettings(max_frames=2_000)
    assert frames_to_go(capped, LoopState(frames=1_500, tracker=early), 20.0) == 500
    # The paper's stop (min_frames 0) with the streak at 50: nothing left.
    paper = TrainSettings(min_frames=0)
    assert frames_to_go(paper, LoopState(frames=9_000, tracker=EpisodeTracker(episodes=400, streak=50)), 12.0) == 0
