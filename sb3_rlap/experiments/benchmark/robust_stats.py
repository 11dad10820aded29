"""The statistics of Agarwal et al. (NeurIPS 2021, "Deep RL at the edge of the statistical precipice"),
computed by their library, rliable: interquartile means (IQM) with stratified-bootstrap confidence
intervals, the probability of improvement, and performance profiles.

Per benchmark (one task): the IQM over seeds of the final ER and SR per algorithm, the probability that
the reference (RLAP-MOP on the same base) scores higher than each other algorithm, ``P(X > Y)``, and the
performance profile of the normalised score ``ER / max_er`` (the fraction of runs above each threshold).
Over benchmarks (:func:`aggregate`): the same on the normalised score, each benchmark a stratum of the
bootstrap. The verdict of a probability of improvement is ``+`` when its CI lies above 0.5, ``-`` below,
``=`` when it holds 0.5, the Welch marks' convention.

Every bootstrap is seeded (:data:`BOOTSTRAP_SEED`), so a report is the same each time it is made.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

BOOTSTRAP_REPS = 2000  # rliable's default for profiles; its 50000 for intervals take minutes per benchmark
BOOTSTRAP_SEED = 0
CONFIDENCE = 0.95
METRICS = ("ER", "SR")
NORMALISED = "ER_fraction"  # ER / max_er, the report's normalised score
PROFILE_TAUS = np.linspace(0.0, 1.0, 51)


@contextlib.contextmanager
def _seeded(seed: int) -> Iterator[None]:
    """NumPy's global generator seeded inside the block and restored after: rliable's stratified bootstrap
    draws its resampling indices with ``np.random.choice``, whatever ``random_state`` it is given."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def _finite(values: Sequence[float | None]) -> np.ndarray:
    array = np.asarray([math.nan if value is None else value for value in values], dtype=float)
    return array[np.isfinite(array)]


def _intervals(
    scores: dict[str, Any], func: Callable[..., np.ndarray], reps: int, seed: int
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """rliable's point estimates and percentile CIs of ``func`` over ``scores`` (seeded)."""
    from rliable import library

    with _seeded(seed):
        return library.get_interval_estimates(scores, func, reps=reps, confidence_interval_size=CONFIDENCE)


def iqm(scores: dict[str, np.ndarray], reps: int = BOOTSTRAP_REPS, seed: int = BOOTSTRAP_SEED) -> dict[str, Any]:
    """IQM with its CI per algorithm and metric.

    :param scores: per algorithm, a ``(runs, metrics)`` array
    :return: per algorithm, ``{"iqm": [per metric], "ci": [[lows], [highs]]}``
    """
    from rliable import metrics

    def func(x: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(x[:, :, k]) for k in range(x.shape[2])])

    # One task; each metric is resampled on its own (rliable's third axis), which leaves each CI as it is.
    points, cis = _intervals({key: value[:, None, :] for key, value in scores.items()}, func, reps, seed)
    return {key: {"iqm": points[key].tolist(), "ci": cis[key].tolist()} for key in scores}


def probability_of_improvement(
    pairs: dict[str, tuple[np.ndarray, np.ndarray]], reps: int = BOOTSTRAP_REPS, seed: int = BOOTSTRAP_SEED
) -> dict[str, Any]:
    """``P(X > Y)`` with its CI per pair and metric (``X`` and ``Y`` resampled independently).

    :param pairs: per name, ``(X, Y)``: two ``(runs, metrics)`` arrays
    :return: per name, ``{"p": [per metric], "ci": [[lows], [highs]]}``
    """
    from rliable import metrics

    def func(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.array(
            [metrics.probability_of_improvement(x[:, k : k + 1], y[:, k : k + 1]) for k in range(x.shape[1])]
        )

    points, cis = _intervals({key: list(pair) for key, pair in pairs.items()}, func, reps, seed)
    return {key: {"p": points[key].tolist(), "ci": cis[key].tolist()} for key in pairs}


def performance_profiles(
    scores: dict[str, np.ndarray],
    taus: np.ndarray = PROFILE_TAUS,
    reps: int = BOOTSTRAP_REPS,
    seed: int = BOOTSTRAP_SEED,
) -> dict[str, Any]:
    """rliable's score distributions (the fraction of runs with a score above each ``tau``) with their CIs.

    :param scores: per algorithm, the runs' scores (1-D)
    :return: ``{"taus": [...], "profiles": {algo: {"fraction": [...], "ci": [[lows], [highs]]}}}``
    """
    from rliable import library

    def above(x: np.ndarray, thresholds: np.ndarray) -> np.ndarray:  # rliable's, vectorised over the thresholds
        return (x.reshape(-1, 1) > thresholds).mean(axis=0)

    with _seeded(seed):
        profiles, cis = library.create_performance_profile(
            {key: value[:, None] for key, value in scores.items()},
            taus,
            custom_profile_func=above,
            reps=reps,
            confidence_interval_size=CONFIDENCE,
        )
    return {
        "taus": [float(tau) for tau in taus],
        "profiles": {key: {"fraction": profiles[key].tolist(), "ci": cis[key].tolist()} for key in scores},
    }


def verdict(ci: Sequence[float]) -> str:
    """``+`` if a probability of improvement's CI lies above 0.5, ``-`` below, ``=`` if it holds 0.5."""
    low, high = ci
    return "+" if low > 0.5 else "-" if high < 0.5 else "="


def _by_metric(names: Sequence[str], values: list[float], ci: list[list[float]], key: str) -> dict[str, Any]:
    return {name: {key: values[k], "ci": [ci[0][k], ci[1][k]]} for k, name in enumerate(names)}


def benchmark_statistics(
    finals: dict[str, dict[str, list[float | None]]],
    references: dict[str, str],
    max_er: float | None,
    reps: int = BOOTSTRAP_REPS,
    seed: int = BOOTSTRAP_SEED,
) -> dict[str, Any]:
    """The rliable statistics of one benchmark (``summary.json``'s ``rliable``).

    :param finals: per algorithm, per metric, the seeds' final values (``summary.json``'s ``final``)
    :param references: per algorithm, the algorithm it is compared with (``REFERENCE_OF``)
    :param max_er: the largest possible ER (the profile's normalisation; ``None`` or 0: the raw ER)
    :return: ``bootstrap`` (its settings), ``iqm`` (per algorithm and metric), ``probability_of_improvement``
        (per algorithm: the reference's over it) and ``performance_profile``
    """
    scores = {}
    for algo, final in finals.items():
        columns = [_finite(final.get(metric, [])) for metric in METRICS]
        runs = min(len(column) for column in columns)
        if runs >= 2:  # a bootstrap of one run says nothing
            scores[algo] = np.stack([column[:runs] for column in columns], axis=1)
    normalise = max_er if max_er else 1.0
    result: dict[str, Any] = {
        "bootstrap": {
            "method": "stratified bootstrap, percentile",
            "reps": reps,
            "seed": seed,
            "confidence": CONFIDENCE,
        },
        "iqm": {},
        "probability_of_improvement": {},
        "profile_score": "ER / max_er" if max_er else "ER",
    }
    for algo, entry in iqm(scores, reps, seed).items():
        result["iqm"][algo] = _by_metric(METRICS, entry["iqm"], entry["ci"], "iqm")
        if max_er:
            result["iqm"][algo][NORMALISED] = {
                "iqm": entry["iqm"][0] / max_er,
                "ci": [entry["ci"][0][0] / max_er, entry["ci"][1][0] / max_er],
            }
    pairs = {algo: (scores[ref], scores[algo]) for algo, ref in references.items() if algo in scores and ref in scores}
    for algo, entry in probability_of_improvement(pairs, reps, seed).items():
        by_metric = _by_metric(METRICS, entry["p"], entry["ci"], "p")
        for metric in by_metric.values():
            metric["verdict"] = verdict(metric["ci"])
        result["probability_of_improvement"][algo] = {"vs": references[algo], **by_metric}
    taus = PROFILE_TAUS if max_er else _raw_taus(scores)
    result["performance_profile"] = performance_profiles(
        {algo: value[:, 0] / normalise for algo, value in scores.items()}, taus, reps, seed
    )
    return result


def _raw_taus(scores: dict[str, np.ndarray]) -> np.ndarray:
    values = np.concatenate([value[:, 0] for value in scores.values()]) if scores else np.zeros(1)
    return np.linspace(values.min(), values.max(), len(PROFILE_TAUS))


def aggregate(
    settings: dict[str, dict[str, np.ndarray]],
    references: dict[str, str],
    reps: int = BOOTSTRAP_REPS,
    seed: int = BOOTSTRAP_SEED,
) -> dict[str, Any]:
    """IQM and probability of improvement over several benchmarks on a normalised score.

    Each benchmark is a stratum: its runs are resampled among themselves (so benchmarks may have
    different numbers of seeds); the IQM is over all runs of all benchmarks, the probability of
    improvement the mean over benchmarks of each one's ``P(X > Y)``, as in rliable.

    :param settings: per benchmark, per algorithm, the runs' normalised scores (1-D); only algorithms
        present in every benchmark are aggregated
    :param references: per algorithm, the algorithm it is compared with
    :return: ``{"iqm": {algo: {"iqm", "ci"}}, "probability_of_improvement": {algo: {"vs", "p", "ci", "verdict"}}}``
    """
    from rliable import metrics

    names = list(settings)
    common = [algo for algo in next(iter(settings.values()), {}) if all(algo in settings[name] for name in names)]
    per_algo = {algo: [settings[name][algo] for name in names] for algo in common}

    def pooled_iqm(*strata: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(np.concatenate(strata))])

    def mean_improvement(*strata: np.ndarray) -> np.ndarray:
        half = len(strata) // 2
        pairs = zip(strata[:half], strata[half:], strict=True)
        return np.array([np.mean([metrics.probability_of_improvement(x[:, None], y[:, None]) for x, y in pairs])])

    points, cis = _intervals(per_algo, pooled_iqm, reps, seed)
    result: dict[str, Any] = {
        "iqm": {
            algo: {"iqm": float(points[algo][0]), "ci": [float(cis[algo][0][0]), float(cis[algo][1][0])]}
            for algo in common
        },
        "probability_of_improvement": {},
    }
    pairs = {
        algo: [*per_algo[ref], *per_algo[algo]] for algo, ref in references.items() if algo in common and ref in common
    }
    points, cis = _intervals(pairs, mean_improvement, reps, seed)
    for algo in pairs:
        ci = [float(cis[algo][0][0]), float(cis[algo][1][0])]
        result["probability_of_improvement"][algo] = {
            "vs": references[algo],
            "p": float(points[algo][0]),
            "ci": ci,
            "verdict": verdict(ci),
        }
    return result
