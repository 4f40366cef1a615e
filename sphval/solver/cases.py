"""Named case presets: the paper's dam breaks and the wall-treatment check.

A preset is only a set of configuration defaults; every value can be overridden with
``--set``. Geometry follows the paper: x along the tank from the reservoir's back wall,
the vertical axis last. The paper's resolution is dx = 0.001 m in 2D (0.01 m in 3D); the
presets default to coarser spacings so that a first run takes about a minute on one core.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .sanity import SanityBounds


@dataclass(frozen=True)
class Comparisons:
    """What a case is validated against: read by ``sphval.validation.compare`` and the
    report, so that a new case declares its comparisons here and nowhere else.

    The names are references of ``sphval.validation.reference`` (or families of them);
    the solver itself never reads this.
    """

    martin_moyce: bool = False  # surge fronts (Table 2 + transcriptions) and Table 6 height
    analytical: bool = False  # Ritter (dry bed) / Stoker (wet bed) front, while in the tank
    at_rest: bool = False  # water at rest: the largest late speed against 2 % sqrt(g H)
    impact: str | None = None  # "yeh-petroff": force on the column and probe velocity
    snapshots: bool = False  # the report draws snapshot panels with the water profiles
    pressure: str | None = None  # "lobovsky-2014" or "spheric-test2": probes.csv vs the experiment


@dataclass(frozen=True)
class Case:
    name: str
    description: str
    defaults: dict = field(default_factory=dict)
    paper_dx: float = 0.001
    paper_dt: float = 5.0e-6
    compare: Comparisons = field(default_factory=Comparisons)
    sanity: SanityBounds = field(default_factory=SanityBounds)  # the run's sanity gate


CASES: dict[str, Case] = {}


def _register(case: Case) -> None:
    CASES[case.name] = case


_register(Case(
    "dry-bed-1",
    "paper 2D dry bed I: d1=0.1, H1=0.2, d2=0.9 m (Martin & Moyce n^2=2; Fig. 4)",
    dict(dim=2, column_width=0.1, column_height=0.2, tank_length=1.0, downstream_depth=0.0,
         tank_height=0.3, dx=0.0025, t_end=0.25, sample_interval=0.0025,
         snapshot_times=(0.0, 0.05, 0.1, 0.15, 0.2, 0.25)),
    compare=Comparisons(martin_moyce=True, snapshots=True),
))
_register(Case(
    "dry-bed-2",
    "paper 2D dry bed II: d1=0.38, H1=0.15, d2=0.76 m (Janosi et al. 2004; Fig. 5)",
    dict(dim=2, column_width=0.38, column_height=0.15, tank_length=1.14, downstream_depth=0.0,
         tank_height=0.3, dx=0.005, t_end=1.0, sample_interval=0.005,
         snapshot_times=(0.0, 0.1, 0.2, 0.3, 0.4, 0.6, 0.8, 1.0)),
    compare=Comparisons(analytical=True, snapshots=True),
))
_register(Case(
    "wet-bed",
    "paper 2D wet bed: as dry bed II with H2=0.018 m downstream (plunging front; Fig. 6)",
    dict(dim=2, column_width=0.38, column_height=0.15, tank_length=1.14, downstream_depth=0.018,
         tank_height=0.3, dx=0.0045, t_end=0.8, sample_interval=0.005,
         snapshot_times=(0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8)),
    compare=Comparisons(analytical=True, snapshots=True),
))
_register(Case(
    "hydrostatic-tank",
    "water at rest in a closed tank, 0.2 m x 0.1 m deep (the wall-treatment check)",
    dict(dim=2, column_width=0.2, column_height=0.1, tank_length=0.2, downstream_depth=0.0,
         tank_height=0.15, dx=0.005, t_end=0.5, sample_interval=0.01,
         snapshot_times=(0.0, 0.5)),
    compare=Comparisons(at_rest=True),
))
_register(Case(
    "column-3d",
    "paper 3D: reservoir 0.4 x 0.6 x 0.4 m in a 1.6 x 0.6 m tank, 0.12 m square column as tall "
    "as the water, H = 0.4 m (Figs. 7-9)",
    # the paper: the column's length, width and height are l, b, H (H the reservoir's depth);
    # the tank walls' height is not given (0.6 m here, above any splash that matters)
    dict(dim=3, column_width=0.4, column_height=0.4, tank_length=1.6, tank_width=0.6,
         downstream_depth=0.0, tank_height=0.6, dx=0.04, t_end=1.0, sample_interval=0.01,
         obstacle_x0=0.9, obstacle_x1=1.02, obstacle_y0=0.24, obstacle_y1=0.36, obstacle_height=0.4,
         snapshot_times=(0.0, 0.2, 0.4, 0.6, 0.8, 1.0)),
    paper_dx=0.01, paper_dt=2.0e-5,
    compare=Comparisons(impact="yeh-petroff"),
))
_register(Case(
    "column-3d-section",
    "the 2D section of column-3d along its centre line, without the column: d1 = H = 0.4 m in "
    "a 1.6 m tank (the paper's claim that the 3D flow is like the 2D one before the column)",
    # the 3D case's time step at the 3D case's spacing, so that a paper-scheme run of the
    # section resolves the same dt = 2e-5 s at dx = 0.01 m
    dict(dim=2, column_width=0.4, column_height=0.4, tank_length=1.6, downstream_depth=0.0,
         tank_height=0.6, dx=0.01, t_end=0.3, sample_interval=0.005,
         snapshot_times=(0.0, 0.1, 0.2, 0.3)),
    paper_dx=0.01, paper_dt=2.0e-5,
    compare=Comparisons(analytical=True, snapshots=True),
))
_register(Case(
    "yeh-petroff-3d",
    "Yeh & Petroff experiment: 1.6 x 0.61 m tank, water 0.4 x 0.3 m, 0.12 m column at x=0.90-1.02 m",
    # The experiment has ~0.01 m of water downstream; 4 particles across it need dx <= 0.0025 m
    # (millions of 3D particles), so the preset is dry at its coarse dx: set downstream_depth=0.01
    # with dx <= 0.0025 to include it.
    dict(dim=3, column_width=0.4, column_height=0.3, tank_length=1.6, tank_width=0.61,
         downstream_depth=0.0, tank_height=0.5, dx=0.02, t_end=1.0, sample_interval=0.005,
         obstacle_x0=0.9, obstacle_x1=1.02, obstacle_y0=0.245, obstacle_y1=0.365,
         probe_x=0.814, probe_y=0.305, probe_z=0.026,
         snapshot_times=(0.0, 0.2, 0.4, 0.6, 0.8, 1.0)),
    paper_dx=0.01, paper_dt=2.0e-5,
    compare=Comparisons(impact="yeh-petroff"),
))
_register(Case(
    "hydrostatic-tank-3d",
    "3D water at rest in a closed 0.2 x 0.2 m tank, 0.1 m deep (the 3D wall check)",
    dict(dim=3, column_width=0.2, column_height=0.1, tank_length=0.2, tank_width=0.2,
         downstream_depth=0.0, tank_height=0.15, dx=0.02, t_end=0.5, sample_interval=0.01,
         snapshot_times=(0.0, 0.5)),
    paper_dx=0.01, paper_dt=2.0e-5,
    compare=Comparisons(at_rest=True),
))

# Lobovsky et al. (2014), H = 300 mm: pressure sensors on the downstream wall (data/lobovsky_2014).
LOBOVSKY_SENSORS = "sensor1:1.61:0.003,sensor2:1.61:0.015,sensor3:1.61:0.030,sensor4:1.61:0.080"
_register(Case(
    "lobovsky-2d",
    "Lobovsky et al. 2014: 1.61 m tank, water 0.6 x 0.3 m, dry bed; pressure sensors 1-4 on "
    "the downstream wall (x = 1.61 m, z = 3, 15, 30, 80 mm)",
    # dx = H/25; the walls are 1 m tall so the run-up on the downstream wall stays inside;
    # t_end = 1.25 s is T = t sqrt(g/H) = 7.15, the end of the sensor-2 record.
    dict(dim=2, column_width=0.6, column_height=0.3, tank_length=1.61, downstream_depth=0.0,
         tank_height=1.0, dx=0.012, t_end=1.25, sample_interval=0.005,
         pressure_probes=LOBOVSKY_SENSORS,
         # the experiment's rate: the percentile series is sampled every 50 us (20 kHz; its
         # data header); each wall-sensor sample is the mean over its 50 us interval
         probe_rate=20000.0,
         snapshot_times=(0.0, 0.25, 0.4, 0.5, 0.75, 1.0, 1.25)),
    compare=Comparisons(pressure="lobovsky-2014", snapshots=True),
))

# SPHERIC Test 2 (Kleefsman et al. 2005), data/spheric_test2. The data header measures x from
# the wall opposite the reservoir; here the reservoir is at x = 0 (every case's convention),
# so x_here = 3.22 m - x_header. Box x = 0.6635-0.8245 -> 2.3955-2.5565, y = 0.295-0.698,
# 0.161 m tall. P1-P4 on the face towards the water (x_header 0.8245 -> 2.3955) at z = 0.021,
# 0.061, 0.101, 0.141; P5-P8 on the top (z = 0.161) at x_header 0.8035, 0.7635, 0.7235,
# 0.6835 -> 2.4165, 2.4565, 2.4965, 2.5365. The header leaves the sensors' y to the test
# document's Fig. 7: they are put on the box's centre line y = 0.4965 (aquagpusph's setup
# puts them on the box's centre line too). Height probes in the file's numbering (its H1 is
# the one nearest the reservoir, see the header): H1 x_header 1.488 -> 1.732, H2 0.992 ->
# 2.228, H3 0.496 -> 2.724, H4 2.638 -> 0.582 (in the reservoir), on the tank's centre line
# y = 0.5 (the header gives no y).
SPHERIC_SENSORS = ",".join(
    [f"P{k + 1}:2.3955:0.4965:{z}" for k, z in enumerate((0.021, 0.061, 0.101, 0.141))]
    + [f"P{k + 5}:{x}:0.4965:0.161" for k, x in enumerate((2.4165, 2.4565, 2.4965, 2.5365))])
SPHERIC_LEVELS = "1.732:0.5,2.228:0.5,2.724:0.5,0.582:0.5"
_register(Case(
    "spheric-test2-3d",
    "SPHERIC Test 2 (Kleefsman et al. 2005): 3.22 x 1 x 1 m tank, water 1.228 x 1 x 0.55 m, "
    "0.161 x 0.403 x 0.161 m box; pressures P1-P8 on the box, height probes H1-H4 "
    "(x mirrored: reservoir at x = 0)",
    # dx = 0.0611 m (9 particles over the 0.55 m depth): a smoke test (the box is 2-3
    # particles tall, about 4 CPU-minutes to t = 2 s); the test document
    # asks for 30 particles over the depth (dx ~ 0.018 m, ~108k fluid particles).
    dict(dim=3, column_width=1.228, column_height=0.55, tank_length=3.22, tank_width=1.0,
         downstream_depth=0.0, tank_height=1.0, dx=0.0611, t_end=2.0, sample_interval=0.01,
         sound_speed=50.0,
         obstacle_x0=2.3955, obstacle_x1=2.5565, obstacle_y0=0.295, obstacle_y1=0.698,
         obstacle_height=0.161,
         pressure_probes=SPHERIC_SENSORS, level_probes=SPHERIC_LEVELS,
         probe_rate=1000.0,  # the experiment's: ~1 ms between samples (its data header)
         snapshot_times=(0.0, 0.4, 1.0, 2.0)),
    paper_dx=0.01, paper_dt=2.0e-5,
    compare=Comparisons(pressure="spheric-test2"),
))
