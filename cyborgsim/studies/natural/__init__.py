"""Natural-walk study: simulate insects walking naturally, then recover the SPEC section 6
parameters from their trajectories alone.

Protocol: each insect of the seed's cohort starts at the arena centre with a random heading and
walks under ``PhysicsWorld`` + ``InsectBrain(NaturalWalk)`` with no stimulation; the true pose
is recorded at 100 Hz. The walks are trials of the study runner (``cyborgsim.studies.runner``,
one per insect, in Dask worker processes; each finished walk is kept, so a rerun resumes); each
is analysed where it ran and the walks, decisions, stops and exits are pooled, the way a lab
pools its animals. Pooling is what makes the rare events measurable: an insect makes
about 7 exits an hour, and beta and P_exit need a few hundred to be known within 15 %.
Default arena 1 m x 1 m (the issue's wall-check box): big enough for free walks of several L
(17.5 cm) between walls, small enough that the insect reaches the walls within minutes and
follows them, so both regimes are measured. In a 2 m box the insect (seed 0), turning
persistently, stayed in the open for the whole 30 min and wall following went unmeasured.

Trajectory analysis (nothing read back from the state machine):
- every sample is labelled *turning* (|yaw rate| over 0.3 s, about one step, above 10 deg/s;
  straight walking wobbles within ~5 deg/s), else *walking* (speed over 0.3 s above 30 % of
  the median walking speed), else *still*; runs under 0.15 s, and "walks" that get less than
  1 cm anywhere (the body rocking in a pause), join the preceding run;
- the *wall band* is the thorax within 4 cm of a wall: capture (an antenna reading of 2 cm)
  happens with the thorax at most ~3.6 cm from the wall, and wall following holds it ~2.5 cm;
  the wall-following share is the share of time in the band;
- free walks are walking runs mostly outside the band. Their length (net displacement) is
  fitted as a normal with right-censoring: a walk that ends in the band was (most likely) cut
  short by wall capture, so it only says L > its length;
- a *decision* in free walking is the pause (turning and still runs) after a free walk that
  ended outside the band; its turn angle is the heading change across it, and it holds a stop
  if it holds a still run of at least 1 s. Persistence: consecutive decisions turning the same
  way. Kappa: von Mises fit (mean 0) of the turn angles of at least 8 deg, conditioned on
  that floor: a turn on the spot of a few degrees lasts a fraction of a second at 20 deg/s and
  often blurs into the walking wobble, so small turns are undercounted and an unconditioned
  fit would read kappa low (checked against the state machine's own log, see below);
- stops are still runs of at least 1 s (the detection floor); their durations are fitted as a
  normal truncated at that floor, which recovers the specified N(36, 24) s truncated at 0;
- along walls one walk of L ends in one decision, so the wall decisions are estimated as the
  distance walked along walls over the fitted mean L. Stop probability pools free and wall
  decisions; exit probability is exits per wall decision. An exit is a pause and the walk
  after it, where the pause starts within 6 cm of a wall after 10 s (90 %) in the band and the
  pause and walk take the thorax more than 4.5 cm from every wall (wall following never took it
  beyond 4.1 cm, and the walk may meet the next wall before it ends). The pause holds the exit
  turn: made in place, it swings the thorax out by up to ~1 cm; made walking along an arc
  (radius = natural speed / turn rate, ~5.7 cm), a steep exit's turn alone carries it ~6 cm
  out, so the walk after it starts well clear of the band;
- beta is the angle from the wall's direction the insect was walking along to the exit walk's
  heading. It is measured only where it is defined and observable whatever its value: the
  exit starts from straight wall following (heading within 15 deg of the wall, thorax within
  3 cm of it, no second wall within 6 cm) with 25 cm of wall clear ahead. Near a corner a
  shallow exit meets the next wall before it clears the band, so it would be missed or read
  as the next turn, and only steep exits would be measured there. The log-normal is fitted to
  the angles of at least 10 deg, conditioned on that floor: a shallower exit gains under
  ~3 cm in one walk and is rarely seen;
- walk lengths are fitted up to 30 cm, conditioned on that: a longer "walk" is two walks
  joined by an unseen small turn (a single L exceeds 30 cm with probability 0.5 %).

Checking the analysis: ``NaturalWalk`` logs what it draws (``DrawLog``); the summary reports,
per parameter, the value of those draws (``realized``, pooled over the insects) and the
analysis's error against it (``error_vs_realized``). The analysis never reads the log. The
floors and thresholds above were set from the log of a development run (seed 0, 24 insects x
60 min): what the trajectory showed of each drawn turn and exit, by angle.
"""

from cyborgsim.studies.natural.fitting import (
    fit_censored_normal,
    fit_log_normal,
    fit_truncated_normal,
    fit_von_mises_kappa,
    parameter_entry,
    realized_parameters,
    summarise,
)
from cyborgsim.studies.natural.plots import PATH_EVERY
from cyborgsim.studies.natural.protocol import (
    STUDY,
    WalkTask,
    cohort_tasks,
    insect_result,
    natural_trial,
    run_natural_study,
    simulate_cohort,
    simulate_natural_walk,
    walk_task,
    walk_task_params,
)
from cyborgsim.studies.natural.segmentation import (
    Measurements,
    Trajectory,
    measure,
    pool_measurements,
)

__all__ = ["PATH_EVERY", "STUDY", "Measurements", "Trajectory", "WalkTask", "cohort_tasks",
           "fit_censored_normal", "fit_log_normal", "fit_truncated_normal",
           "fit_von_mises_kappa", "insect_result", "measure", "natural_trial",
           "parameter_entry", "pool_measurements", "realized_parameters", "run_natural_study",
           "simulate_cohort", "simulate_natural_walk", "summarise", "walk_task",
           "walk_task_params"]
