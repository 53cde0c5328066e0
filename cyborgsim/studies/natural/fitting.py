"""Natural-walk study, the fits and the summary: each parameter from the pooled measurements,
with its interval, next to the specified and the drawn value."""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy import optimize, special, stats

from cyborgsim.body.natural_walk import DrawLog, NaturalWalkParams
from cyborgsim.studies.natural.segmentation import (
    MAX_WALK_M,
    MIN_DEPARTURE_DEG,
    MIN_STOP_S,
    MIN_TURN_DEG,
    WALL_BAND_M,
    Measurements,
)

MIN_PRECISE_N = 30


# --------------------------------------------------------------------- fits
def fit_censored_normal(complete: np.ndarray, censored: np.ndarray,
                        upper: float = math.inf) -> tuple[float, float]:
    """ML mean and sd of a normal from complete values and right-censored ones (> value),
    conditioned on values <= ``upper``: complete values above it are dropped, and censored
    ones at or above it say nothing and are dropped too."""
    complete = np.asarray(complete, dtype=float)
    censored = np.asarray(censored, dtype=float)
    complete = complete[complete <= upper]
    censored = censored[censored < upper]

    def nll(theta: np.ndarray) -> float:
        mu, log_sd = theta
        sd = math.exp(log_sd)
        below = stats.norm.logcdf(upper, mu, sd) if math.isfinite(upper) else 0.0
        tail = stats.norm.sf(censored, mu, sd) - stats.norm.sf(upper, mu, sd)
        return -(np.sum(stats.norm.logpdf(complete, mu, sd))
                 + np.sum(np.log(np.maximum(tail, 1e-300)))
                 - (complete.size + censored.size) * below)
    start = np.array([np.mean(complete), math.log(max(np.std(complete), 1e-3))])
    res = optimize.minimize(nll, start, method="Nelder-Mead")
    return float(res.x[0]), float(math.exp(res.x[1]))


def fit_truncated_normal(values: np.ndarray, low: float) -> tuple[float, float]:
    """ML mean and sd of the parent normal of values observed only above ``low``."""
    def nll(theta: np.ndarray) -> float:
        mu, log_sd = theta
        sd = math.exp(log_sd)
        return -(np.sum(stats.norm.logpdf(values, mu, sd))
                 - len(values) * stats.norm.logsf(low, mu, sd))
    start = np.array([np.mean(values), math.log(max(np.std(values), 1e-3))])
    res = optimize.minimize(nll, start, method="Nelder-Mead")
    return float(res.x[0]), float(math.exp(res.x[1]))


def fit_log_normal(values: np.ndarray, low: float) -> tuple[float, float]:
    """ML median and geometric sd of a log-normal from the values >= ``low`` (>0), conditioned
    on that floor; NaN with fewer than two such values."""
    kept = np.asarray(values, dtype=float)
    kept = kept[kept >= low]
    if kept.size < 2:
        return math.nan, math.nan
    mu, sigma = fit_truncated_normal(np.log(kept), math.log(low))
    return math.exp(mu), math.exp(sigma)


def fit_von_mises_kappa(angles_rad: np.ndarray, min_abs_rad: float = 0.0) -> float:
    """ML concentration of a von Mises with mean 0 from the angles with |angle| >= min_abs_rad
    (the others are dropped and the likelihood conditioned on |angle| >= min_abs_rad)."""
    kept = np.abs(np.asarray(angles_rad, dtype=float))
    kept = kept[kept >= min_abs_rad]
    if kept.size == 0:
        return 0.0
    sum_cos = float(np.sum(np.cos(kept)))

    def nll(kappa: float) -> float:
        # log I0(k) = log i0e(k) + k; P(|angle| >= a) = 2 sf(a).
        log_norm = math.log(special.i0e(kappa)) + kappa
        log_kept = math.log(2.0 * stats.vonmises.sf(min_abs_rad, kappa)) if min_abs_rad else 0.0
        return -(kappa * sum_cos - kept.size * (log_norm + log_kept))

    return float(optimize.minimize_scalar(nll, bounds=(0.0, 500.0), method="bounded").x)



# --------------------------------------------------------------------- summary
def parameter_entry(measured: float | None, specified: float | None, n: int,
           spread: float = 0.0, ci95: tuple[float, float] | None = None,
           **extra: object) -> dict:
    """One recovered parameter; recovered = within 15 % of the specified value or within its
    stated spread, whichever is wider. ``ci95``: the estimate's 95 % sampling interval;
    consistent = the specified value lies inside it (the estimate differs from it by no more
    than sampling noise allows); precise_enough = the interval is no wider than the tolerance
    on either side, so the study had samples enough to tell a miss from noise (never from
    fewer than MIN_PRECISE_N samples, too few for a bootstrap interval to be trusted)."""
    entry: dict = {"measured": measured, "specified": specified, "n": n}
    if specified is not None:
        tolerance = max(0.15 * abs(specified), spread)
        entry["tolerance"] = tolerance
        entry["recovered"] = measured is not None and abs(measured - specified) <= tolerance
        if ci95 is not None:
            entry["ci95"] = [float(ci95[0]), float(ci95[1])]
            entry["consistent_with_specified"] = bool(ci95[0] <= specified <= ci95[1])
            entry["precise_enough"] = bool(n >= MIN_PRECISE_N
                                           and (ci95[1] - ci95[0]) / 2 <= tolerance)
    entry.update(extra)
    return entry


def _wilson(successes: float, trials: float) -> tuple[float, float] | None:
    """95 % Wilson score interval of a proportion."""
    if trials <= 0:
        return None
    z = 1.96
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / (
        1 + z * z / trials)
    return centre - half, centre + half


def _bootstrap(values: np.ndarray, statistic, seed: int = 0,
               resamples: int = 400) -> tuple[float, float] | None:
    """95 % percentile bootstrap interval of ``statistic(values)``."""
    values = np.asarray(values)
    if len(values) < 3:
        return None
    rng = np.random.default_rng(seed)
    stats = [statistic(values[rng.integers(0, len(values), len(values))])
             for _ in range(resamples)]
    return float(np.nanpercentile(stats, 2.5)), float(np.nanpercentile(stats, 97.5))


def summarise(m: Measurements, params: NaturalWalkParams,
               speeds: list[tuple[float, float]]) -> dict:
    """Measured vs specified, per FSM parameter (see the module docstring for the method).
    ``speeds``: per insect with complete free walks, (mean walk speed measured, the profile's
    natural speed), m/s."""
    p = params
    n_walks = len(m.walk_lengths_m) + len(m.censored_lengths_m)
    length_mean = length_sd = None
    # Walks as rows (length m, 1 if censored), so that the bootstrap resamples them together.
    walks = np.concatenate([np.column_stack([m.walk_lengths_m, np.zeros(len(m.walk_lengths_m))]),
                            np.column_stack([m.censored_lengths_m,
                                             np.ones(len(m.censored_lengths_m))])])

    def fit_walks(rows: np.ndarray) -> tuple[float, float]:
        censored = rows[:, 1] > 0
        return fit_censored_normal(rows[~censored, 0], rows[censored, 0], MAX_WALK_M)

    if len(m.walk_lengths_m) >= 3:
        length_mean, length_sd = fit_walks(walks)
    min_turn = math.radians(MIN_TURN_DEG)
    fit_kappa = functools.partial(fit_von_mises_kappa, min_abs_rad=min_turn)
    kappa = fit_kappa(m.turn_angles_rad) if len(m.turn_angles_rad) >= 3 else None
    persistence = float(np.mean(m.same_way)) if len(m.same_way) else None
    free_stops = int(np.sum(m.decision_stopped))
    wall_stops = int(np.sum(m.stop_in_band))
    wall_decisions = m.wall_distance_m / length_mean if length_mean else None
    if wall_decisions is not None and wall_decisions < 1.0:
        wall_decisions = None  # (almost) no walking along walls: nothing to count against
    decisions = len(m.decision_stopped) + (wall_decisions or 0.0)
    stop_probability = (free_stops + wall_stops) / decisions if decisions > 0 else None
    stop_mean = stop_sd = None
    if len(m.stop_durations_s) >= 3:
        stop_mean, stop_sd = fit_truncated_normal(m.stop_durations_s, MIN_STOP_S)
    exit_probability = m.exits / wall_decisions if wall_decisions else None
    n_beta = len(m.departures_rad)
    beta_median = beta_gsd = None
    if np.sum(np.degrees(m.departures_rad) >= MIN_DEPARTURE_DEG) >= 3:
        beta_median, beta_gsd = fit_log_normal(np.degrees(m.departures_rad), MIN_DEPARTURE_DEG)
    speed = float(np.mean([v for v, _ in speeds])) if speeds else None
    own_speed = float(np.mean([v for _, v in speeds])) if speeds else None
    return {
        "straight_walk_length_m": parameter_entry(
            length_mean, p.walk_length_mean_m, n_walks, p.walk_length_sd_m,
            ci95=_bootstrap(walks, lambda v: fit_walks(v)[0]),
            complete=len(m.walk_lengths_m), censored=len(m.censored_lengths_m),
            longer_than_max=int(np.sum(m.walk_lengths_m > MAX_WALK_M)),
            method=f"normal ML fit, walks ending in the wall band right-censored, conditioned "
                   f"on L <= {MAX_WALK_M} m (longer ones: two walks joined by an unseen turn)"),
        "straight_walk_length_sd_m": parameter_entry(
            length_sd, p.walk_length_sd_m, n_walks,
            ci95=_bootstrap(walks, lambda v: fit_walks(v)[1])),
        "turn_angle_kappa": parameter_entry(
            kappa, p.turn_kappa, len(m.turn_angles_rad),
            ci95=_bootstrap(m.turn_angles_rad, fit_kappa),
            fitted_turns=int(np.sum(np.abs(m.turn_angles_rad) >= min_turn)),
            method=f"von Mises ML fit conditioned on |alpha| >= {MIN_TURN_DEG} deg",
            mean_abs_turn_deg=(float(np.degrees(np.mean(np.abs(m.turn_angles_rad))))
                               if len(m.turn_angles_rad) else None),
            note="concentration open in SPEC; specified = the model's chosen value"),
        "turn_persistence": parameter_entry(persistence, p.turn_persistence, len(m.same_way),
                                   ci95=_wilson(float(np.sum(m.same_way)), len(m.same_way))),
        "stop_probability": parameter_entry(
            stop_probability, p.stop_probability, round(decisions),
            ci95=_wilson(free_stops + wall_stops, decisions),
            free_decisions=len(m.decision_stopped), free_stops=free_stops,
            wall_decisions_estimated=wall_decisions, wall_stops=wall_stops,
            method="stops per decision; wall decisions = distance along walls / fitted L"),
        "stop_duration_s": parameter_entry(
            stop_mean, p.stop_mean_s, len(m.stop_durations_s), p.stop_sd_s,
            ci95=_bootstrap(m.stop_durations_s,
                            lambda v: fit_truncated_normal(v, MIN_STOP_S)[0]),
            raw_mean_s=float(np.mean(m.stop_durations_s)) if len(m.stop_durations_s) else None,
            method=f"parent normal of a normal truncated at the {MIN_STOP_S} s detection floor"),
        "stop_duration_sd_s": parameter_entry(stop_sd, p.stop_sd_s, len(m.stop_durations_s)),
        "exit_probability": parameter_entry(exit_probability, p.exit_probability, m.exits,
                                   ci95=_wilson(m.exits, wall_decisions or 0.0),
                                   wall_decisions_estimated=wall_decisions),
        "departure_angle_median_deg": parameter_entry(
            beta_median, p.departure_median_deg, n_beta,
            ci95=_bootstrap(np.degrees(m.departures_rad),
                            lambda v: fit_log_normal(v, MIN_DEPARTURE_DEG)[0]),
            values_deg=np.degrees(m.departures_rad),
            fitted_exits=int(np.sum(np.degrees(m.departures_rad) >= MIN_DEPARTURE_DEG)),
            method=f"log-normal ML fit conditioned on beta >= {MIN_DEPARTURE_DEG} deg",
            note="exits made in a corner have no single wall to measure beta from"),
        "departure_angle_gsd": parameter_entry(
            beta_gsd, p.departure_gsd, n_beta,
            ci95=_bootstrap(np.degrees(m.departures_rad),
                            lambda v: fit_log_normal(v, MIN_DEPARTURE_DEG)[1])),
        "wall_following_share": parameter_entry(
            float(np.mean(m.in_band)), None, len(m.in_band),
            band_m=WALL_BAND_M, criterion="> 0.5 in a 1 m x 1 m box (issue 3); SPEC gives none"),
        "natural_speed_mps": parameter_entry(
            speed, own_speed, len(speeds), 0.0,
            walks=len(m.walk_speeds_mps),
            sd_between_insects=float(np.std([v for v, _ in speeds])) if speeds else None,
            sd_walks=float(np.std(m.walk_speeds_mps)) if len(m.walk_speeds_mps) else None,
            method="mean over insects of the mean speed of complete free walks",
            population="2.0 +- 0.3 cm/s (SPEC); specified = the mean of these insects' own "
                       "natural speeds"),
    }


def realized_parameters(drawn: DrawLog) -> dict[str, float | None]:
    """The parameters of what the state machine actually drew, keyed like the summary: the
    sample the trajectory analysis should recover. It differs from the specified values by
    sampling alone."""
    lengths = np.array(drawn.walk_lengths_m)
    turns = np.array(drawn.free_turns_rad)
    stops = np.array(drawn.stop_durations_s)
    departures = np.degrees(drawn.departures_rad)
    stop_mean = stop_sd = None
    if len(stops) >= 3:
        stop_mean, stop_sd = fit_truncated_normal(stops, 0.0)
    log_beta = np.log(departures)
    return {
        "straight_walk_length_m": float(np.mean(lengths)) if len(lengths) else None,
        "straight_walk_length_sd_m": float(np.std(lengths)) if len(lengths) > 1 else None,
        "turn_angle_kappa": fit_von_mises_kappa(turns) if len(turns) else None,
        "turn_persistence": (float(np.mean(np.sign(turns[1:]) == np.sign(turns[:-1])))
                             if len(turns) > 1 else None),
        "stop_probability": (float(np.mean(drawn.decisions_stopped))
                             if drawn.decisions_stopped else None),
        "stop_duration_s": stop_mean,
        "stop_duration_sd_s": stop_sd,
        "exit_probability": (float(np.mean(drawn.wall_decisions_exit))
                             if drawn.wall_decisions_exit else None),
        "departure_angle_median_deg": float(np.exp(np.mean(log_beta))) if len(log_beta) else None,
        "departure_angle_gsd": (float(np.exp(np.std(log_beta, ddof=1)))
                                if len(log_beta) > 1 else None),
    }
