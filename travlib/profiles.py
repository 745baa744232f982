"""The scale switch: ``smoke``, ``default`` or ``paper``, read in one place.

The profile is chosen by the environment variable ``TRAVLIB_PROFILE``
(default: ``default``). Every chapter and command that does expensive work
asks :func:`current_profile` how much to do; nothing else reads the variable.

==========  ===========================================================
profile     use
==========  ===========================================================
smoke       tests and CI: each chapter well under a minute
default     the book on a 2-core laptop
paper       the paper's full scale (30 / 10 terrains, 450k / 150k samples)
==========  ===========================================================
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace

from .errors import TravlibError

ENV_VAR = "TRAVLIB_PROFILE"


@dataclass(frozen=True)
class Profile:
    """How much work each stage does.

    Attributes
    ----------
    name : str
        ``smoke``, ``default`` or ``paper``.
    training_terrains, evaluation_terrains : int
        How many terrains of each named set are used (the sets hold 30 and 10).
    training_samples, evaluation_samples : int
        Target sizes of the class-balanced views of the training and synthetic evaluation
        datasets [samples] (the natural views are larger). The default profile's 165k / 50k
        are what it takes to reach 1,000 / 300 distinct stop sites (:data:`DATASET_TARGETS
        <travlib.sim.dataset.DATASET_TARGETS>`): a 20 s run of the P3-AT is stopped in about
        1.7 places (150k gave 955 training stop sites from 553 runs).
    real_samples : int
        Target size of the balanced view of each real-map evaluation dataset [samples].
    turn_runs : int
        Turn-in-place runs of the ``training_turn`` dataset (one labelled sample each): the
        default profile's 3,000 and the paper profile's 20,000. A turn run is cheap (at most a
        4.1 s window, ended once the robot has turned 45 degrees: ``RunConfig.turn_exit``; 3,000
        on the training terrains take 4 to 5 minutes of 2 cores), and the turn CNN, which tells the two
        directions apart (a clockwise turn is read from the mirrored patch), learns from
        nothing else.
    turn_eval_runs : int
        Turn-in-place runs of every other turn dataset (``evaluation_turn``, ``quarry_turn``,
        ...): 1,000 in the default profile, 3,000 at the paper profile (the paper's turn test
        sets). Issue 18 asks for 3,000 / 20,000 here too; the default book's 30 minutes on 2
        cores do not hold 3 x 3,000 turn runs beside the rest (about 13 minutes of them), so the
        evaluation sets stay at these sizes and their intervals say how much that costs.
    workers : int
        Default number of local worker processes.
    cnn_epochs : int
        Most epochs of a CNN training run (early stopping may end it sooner).
    cnn_samples_per_epoch : int or None
        Samples drawn per CNN epoch (``None``: one pass over the training split); 15,000 is
        the epoch of the paper's public code (100 batches of 150).
    plan_checks : int
        Planned paths executed in simulation to check their predicted probability
        (:func:`travlib.plan.check_plans`, chapter 8).
    replay_runs_per_terrain : int or None
        Recorded runs of each terrain replayed in chapter 4 (``None``: all of them).
    n_boot : int
        Bootstrap resamples of the 95 % intervals the chapters print.
    map_headings : int
        Headings of the dense maps the chapters compute (the paper's 32).
    map_stride_m : float
        Cell side of those maps [m] (the paper's 0.1 m).
    maps_shown : tuple of str
        Registered real maps chapter 6 maps and scores.
    bars_test_full : bool
        Chapter 5's Bars test on every bar segment in both directions (else the longest
        segment of each height, one way).
    cost_terrains, cost_runs : int
        Chapter 7's timing: terrains generated, and simulated runs per terrain.
    cost_run_s : float
        Length of each timed run [s of simulated time].
    cost_batches : int
        Training batches timed.
    cost_map_side_m : float
        Side of the heightmap whose dense map is timed [m].
    """

    name: str
    training_terrains: int
    evaluation_terrains: int
    training_samples: int
    evaluation_samples: int
    real_samples: int
    turn_runs: int
    turn_eval_runs: int = 0
    workers: int = 2
    cnn_epochs: int = 10
    cnn_samples_per_epoch: int | None = None
    plan_checks: int = 240
    replay_runs_per_terrain: int | None = None
    n_boot: int = 1000
    map_headings: int = 32
    map_stride_m: float = 0.1
    maps_shown: tuple[str, ...] = ("quarry", "sullens", "eth_asl", "slope")
    bars_test_full: bool = True
    cost_terrains: int = 9
    cost_runs: int = 3
    cost_run_s: float = 8.0
    cost_batches: int = 30
    cost_map_side_m: float = 10.0

    def __post_init__(self) -> None:
        if self.turn_eval_runs <= 0:  # a profile written before the two were told apart
            object.__setattr__(self, "turn_eval_runs", self.turn_runs)

    def scaled(self, **changes) -> Profile:
        """A copy with some fields overridden."""
        return replace(self, **changes)


PROFILES: dict[str, Profile] = {
    "smoke": Profile("smoke", training_terrains=4, evaluation_terrains=2, training_samples=1_500,
                     evaluation_samples=600, real_samples=300, turn_runs=8, turn_eval_runs=8, workers=1,
                     cnn_epochs=2, cnn_samples_per_epoch=1_024, plan_checks=6, replay_runs_per_terrain=2,
                     n_boot=100, map_headings=8, map_stride_m=0.2, maps_shown=("quarry",),
                     bars_test_full=False,
                     cost_terrains=3, cost_runs=1, cost_run_s=3.0, cost_batches=5, cost_map_side_m=5.0),
    "default": Profile("default", training_terrains=30, evaluation_terrains=10, training_samples=165_000,
                       evaluation_samples=50_000, real_samples=5_000, turn_runs=3_000, turn_eval_runs=1_000,
                       cnn_epochs=12, cnn_samples_per_epoch=15_000),
    "paper": Profile("paper", training_terrains=30, evaluation_terrains=10, training_samples=450_000,
                     evaluation_samples=150_000, real_samples=100_000, turn_runs=20_000, turn_eval_runs=3_000,
                     cnn_epochs=100, cnn_samples_per_epoch=15_000, plan_checks=1_000),
}


def get_profile(name: str) -> Profile:
    """The profile called ``name``; a clear error for an unknown one."""
    try:
        return PROFILES[name]
    except KeyError:
        raise TravlibError(f"unknown profile {name!r}; choose one of {', '.join(PROFILES)}") from None


def current_profile() -> Profile:
    """The profile named by ``$TRAVLIB_PROFILE`` (``default`` when unset)."""
    return get_profile(os.environ.get(ENV_VAR, "default").strip() or "default")
