"""A study run from Python, and a results directory read into pandas.

:func:`experiment` runs what ``mergeplan experiment --out DIR`` runs (the same trials, the
same ``trials.csv``, ``summary.json``, ``summary.md`` and ``config.toml``; no plots: draw
them with ``mergeplan report DIR``, or from the DataFrames). :func:`read_results` reads any
such directory, the command's or this function's, into :class:`Results`.
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path
from typing import Any

from mergeplan._core import run_experiment
from mergeplan.env import _config


def _pandas():
    try:
        import pandas
    except ImportError:
        raise ImportError(
            "reading results into DataFrames needs pandas: pip install pandas "
            "(or pip install './crates/mergeplan-py[results]')"
        ) from None
    return pandas


def _flatten(row: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """One summary row as flat columns: an interval ``x_ci95`` as ``x_ci95_lo`` and
    ``x_ci95_hi``, a nested ``{"median": m, ...}`` as ``x_median``, ..."""
    out: dict[str, Any] = {}
    for key, value in row.items():
        name = prefix + key
        if isinstance(value, dict):
            out.update(_flatten(value, name + "_"))
        elif isinstance(value, list) and len(value) == 2 and name.endswith("ci95"):
            out[name + "_lo"], out[name + "_hi"] = value
        else:
            out[name] = value
    return out


class Results:
    """A results directory of ``mergeplan experiment`` (or :func:`experiment`).

    Attributes are read when first asked for: ``trials`` (``trials.csv``: one row per trial,
    columns as the file's, missing values as NaN), ``rates`` (``summary.json``'s per
    strategy and true c rows, flat: ``hard_brake_rate``, ``hard_brake_ci95_lo``, ...,
    ``time_to_merge_median``), ``summary`` (``summary.json`` as a dict), ``estimates``
    (``estimates.csv`` if the study wrote one, else None), ``failed`` (``failed.csv``'s
    rows, empty when no trial failed) and ``config_toml`` (the configuration the study ran,
    as text; ``mergeplan.Config(path=results.path / "config.toml")`` reads it back).
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        if not (self.path / "trials.csv").is_file():
            raise FileNotFoundError(f"{self.path}: not a results directory (no trials.csv)")
        self._cache: dict[str, Any] = {}
        #: What the run did, when :func:`experiment` made it (else None).
        self.run: dict[str, Any] | None = None

    def _once(self, key: str, read):
        if key not in self._cache:
            self._cache[key] = read()
        return self._cache[key]

    @property
    def trials(self):
        return self._once("trials", lambda: _pandas().read_csv(self.path / "trials.csv"))

    @property
    def summary(self) -> dict[str, Any]:
        def read():
            p = self.path / "summary.json"
            if not p.is_file():
                raise FileNotFoundError(f"{p}: no summary (an interrupted run? `mergeplan report {self.path}` writes it)")
            with open(p) as f:
                return json.load(f)

        return self._once("summary", read)

    @property
    def rates(self):
        return self._once(
            "rates", lambda: _pandas().DataFrame([_flatten(r) for r in self.summary["strategies"]])
        )

    @property
    def estimates(self):
        p = self.path / "estimates.csv"
        return self._once("estimates", lambda: _pandas().read_csv(p) if p.is_file() else None)

    @property
    def failed(self):
        p = self.path / "failed.csv"
        return self._once("failed", lambda: _pandas().read_csv(p) if p.is_file() else _pandas().DataFrame())

    @property
    def config_toml(self) -> str:
        return self._once("config", lambda: (self.path / "config.toml").read_text())

    def __repr__(self) -> str:
        return f"mergeplan.Results({str(self.path)!r})"


def read_results(path: str | os.PathLike[str]) -> Results:
    """The results directory at ``path`` (``FileNotFoundError`` if it holds no trials)."""
    return Results(path)


def experiment(
    config: Any = None,
    *,
    out: str | os.PathLike[str],
    set: Any = None,
    trials: int | None = None,
    seed: int | None = None,
    strategies: list[str] | None = None,
    threads: int | None = None,
    resume: bool = False,
    force: bool = False,
) -> Results:
    """Runs a study as ``mergeplan experiment --out OUT`` does, and returns its results.

    ``config`` and ``set`` are read as :class:`mergeplan.MergeEnv` reads them (TOML text, a
    dict, a path, a :class:`mergeplan.Config`; ``set`` as ``--set``); ``trials``, ``seed``,
    ``strategies``, ``threads``, ``resume`` and ``force`` are the command's flags. Same
    configuration and seed, same ``trials.csv`` as the command, whatever ``threads``. A bad
    value raises ``ValueError`` with the command's message before anything is written.
    Trials that fail are recorded in ``failed.csv`` and ``Results.failed``, with a warning;
    ``resume=True`` runs them again. The run holds the interpreter's lock released, so other
    Python threads go on.
    """
    cfg = _config(config, set)
    if strategies is not None and isinstance(strategies, str):
        strategies = [s.strip() for s in strategies.split(",")]
    run = run_experiment(
        cfg,
        os.fspath(out),
        trials=trials,
        seed=seed,
        strategies=strategies,
        threads=threads,
        resume=resume,
        force=force,
    )
    if run["failed"]:
        warnings.warn(
            f"{len(run['failed'])} trials failed (recorded in failed.csv; resume=True retries): "
            + "; ".join(run["failed"][:3]),
            RuntimeWarning,
            stacklevel=2,
        )
    results = Results(out)
    results.run = run
    return results
