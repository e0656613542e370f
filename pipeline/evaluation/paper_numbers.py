"""The paper's published numbers (../shared/paper/eddqn-paper.tex), one run per approach, for the tables that put
canopy's beside them. `None` is the paper's "fail". Times are kept in the paper's own unit per table: seconds for
F100 in Table test_sizes, minutes elsewhere; the training time in minutes (the paper mixes minutes and hours)."""

from __future__ import annotations

# Table training_forest: steps (avg), completed, reward (avg), time (min)
TRAINING = {"dqn": (111.38, 142, -24.94, 64.24), "ddqn": (99.53, 190, -21.80, 1.21 * 60),
            "drqn100": (179.84, 310, -42.44, 10.99 * 60), "drqn1000": (180.67, 311, -42.62, 11.17 * 60),
            "eddqn": (64.21, 321, -42.42, 4.11 * 60)}

# Tables test_sizes, test_weather, test_domains: time, obstacles, predictions, corrections, random.
# The time is in seconds for F100 and in minutes for every other test, as the paper prints it.
MISSIONS = {
    "F100": {"dqn": (362.1, 12, 231, 4, 19), "ddqn": (353.0, 16, 221, 0, 11), "drqn100": (350.5, 8, 224, 104, 14),
             "drqn1000": (28.49 * 60, 28, 1306, 636, 64), "eddqn": (368.2, 8, 233, 117, 21)},
    "F400": {"dqn": (22.67, 121, 746, 18, 40), "ddqn": (24.62, 156, 749, 403, 37),
             "drqn100": (21.99, 119, 786, 288, 40), "drqn1000": (30.79, 158, 1082, 229, 56),
             "eddqn": (27.00, 142, 954, 476, 41)},
    "s15": {"dqn": None, "ddqn": (29.23, 159, 1029, 6, 50), "drqn100": (26.38, 144, 929, 165, 56),
            "drqn1000": (28.49, 152, 990, 112, 60), "eddqn": (29.63, 172, 997, 493, 66)},
    "s30": {"dqn": None, "ddqn": None, "drqn100": (28.21, 124, 1077, 266, 51), "drqn1000": None,
            "eddqn": (30.96, 173, 1058, 525, 61)},
    "d15": {"dqn": None, "ddqn": None, "drqn100": (29.48, 151, 1082, 364, 59), "drqn1000": (45.65, 195, 1735, 529, 106),
            "eddqn": (26.44, 137, 931, 458, 49)},
    "d30": {"dqn": None, "ddqn": (23.67, 95, 894, 14, 56), "drqn100": (29.55, 177, 1029, 329, 56), "drqn1000": None,
            "eddqn": (23.85, 114, 862, 427, 35)},
    "f15": {"dqn": (28.11, 414, 990, 3, 58), "ddqn": None, "drqn100": (32.73, 151, 1213, 511, 61), "drqn1000": None,
            "eddqn": (30.46, 114, 1054, 523, 59)},
    "f30": {"dqn": None, "ddqn": (35.33, 238, 1186, 63, 53), "drqn100": (35.64, 206, 1262, 443, 74),
            "drqn1000": None, "eddqn": (29.95, 166, 1052, 517, 51)},
    "P400": {"dqn": (23.29, 4, 1115, 34, 55), "ddqn": (35.56, 4, 1740, 305, 84), "drqn100": (12.87, 3, 577, 256, 24),
             "drqn1000": (12.90, 0, 583, 208, 29), "eddqn": (13.97, 0, 612, 307, 21)},
    "S400": {"dqn": (12.67, 0, 575, 57, 31), "ddqn": (12.97, 0, 589, 5, 27), "drqn100": (12.90, 0, 583, 208, 29),
             "drqn1000": None, "eddqn": (13.34, 0, 583, 292, 30)},
}
SECONDS_TESTS = ("F100",)  # the paper prints these tests' time in seconds

# Table ddrn_ours: steps (avg), reward (avg), time (min), for the approaches that completed all six weather tests.
DDRN_OURS = {"s15": {"drqn100": (7.35, 0.6315, 26.38), "eddqn": (7.5, 0.4162, 29.63)},
             "d15": {"drqn100": (8.2, 0.4452, 29.48), "eddqn": (7.45, 0.4883, 26.44)},
             "f15": {"drqn100": (8.8, 0.2573, 32.73), "eddqn": (7.5, 0.5079, 30.46)},
             "s30": {"drqn100": (9.25, 0.1642, 28.21), "eddqn": (7.48, 0.4617, 30.96)},
             "d30": {"drqn100": (7.41, 0.6467, 29.55), "eddqn": (7.23, 0.5224, 23.85)},
             "f30": {"drqn100": (8.03, 0.4875, 35.64), "eddqn": (7.36, 0.5365, 29.95)}}
