"""Uncertainty-aware merge planning: the merge world of `mergeplan` as a gymnasium
environment (:class:`MergeEnv`, registered as ``mergeplan/Merge-v0``; :class:`MergeVectorEnv`
stepping many of its worlds in Rust, its vector entry point), the configuration
the ``mergeplan`` command reads (:class:`Config`), one trial as ``mergeplan run`` runs it
(:func:`run_trial`), a study as ``mergeplan experiment`` runs it (:func:`experiment`) with its
results in pandas (:func:`read_results`), and the planner and its estimator on observations
you supply (:class:`Planner`, :class:`Estimator`)."""

from mergeplan._core import Config, Estimator, Planner, __version__, run_trial
from mergeplan.env import ENV_ID, MergeEnv
from mergeplan.results import Results, experiment, read_results
from mergeplan.vector import MergeVectorEnv

__all__ = [
    "Config",
    "ENV_ID",
    "Estimator",
    "MergeEnv",
    "MergeVectorEnv",
    "Planner",
    "Results",
    "__version__",
    "experiment",
    "read_results",
    "run_trial",
]


def _register() -> None:
    import gymnasium

    # Importing twice (a reload, a test) must not warn that the id is overridden.
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID,
            entry_point="mergeplan.env:MergeEnv",
            vector_entry_point="mergeplan.vector:MergeVectorEnv",
        )


_register()
