# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Training, validation and test data of the inverse damper model (the paper's section 3.1).

A batch of quarter cars (:class:`mr_damper_plant.QuarterCar`) is driven over
ISO 8608 random roads while the coil current follows a random signal in
[0, I_max]; at every 1 ms sample the damper stroke (m), stroke rate (m/s),
damper force (N, the forward Bouc-Wen model) and the current in effect (A)
are recorded. The inverse model maps (stroke, stroke rate, force) to current.

Current signal: random levels held for random durations
---------------------------------------------------------
The paper drives the damper with "random white noise" current. Sampled at
1 kHz, white noise is unphysical: an MR damper coil has an electrical and
magnetic time constant of a few milliseconds and cannot follow a new current
every millisecond. It also leaves the network little to learn: each sample's
current would show in the force only through the instantaneous terms
c0(I) x' and alpha(I) z, while z itself mixes the currents of the last few
samples (it settles over 0.03-0.1 mm of stroke, several ms at the stroke
rates of a road), and no sample's current would say anything about the next,
so the Elman's context would have nothing to carry.
Here every level is drawn uniformly from [0, I_max] and held for a duration
drawn uniformly from ``hold_range_s`` (default 10-100 ms: the update period
of slow semi-active controllers down to a few coil time constants). The
current stays uniformly distributed over [0, I_max] (the paper's principle 1),
the force settles to each level, and the context can carry a level across
the samples where the force hardly shows it (near stroke reversals, where z
has not settled). Measured on the shipped model's test set: most of the
Elman's error sits in the first few milliseconds after a level change and at
|stroke rate| < 0.01 m/s (see the report's breakdown).

Splits
------
Train, validation and test sets come from disjoint road seeds (and their
current signals from seeds derived from the road seed), so the test set is
never seen in training; :func:`check_disjoint` proves it. The shipped
model's recipe (:func:`wide_recipe`) covers every ISO 8608 class A-E at
10-30 m/s, at the paper's installation ratio 1.0 and at 0.63
(docs/architecture.md, section 6), so the strokes and forces of all these
roads and both vehicle set-ups are inside the training range; the first
shipped model's class-C-centred recipe is :func:`class_c_recipe`. The test
runs of both recipes are the same (class C mainly, the paper's condition).

Law-driven runs
---------------
Random held levels do not contain the requests a control law issues: a
law asks for the least damping (0 A) much of the time and moves its request
every sample. A :class:`Scenario` with ``law`` set runs that force law in closed loop and
turns each request into current with the exact inverse of the forward model, so
the data also hold the (stroke, stroke rate, force) the laws produce and the
current that gives them. The laws are the control package's, which depends on
this one: they come in as the ``law_command`` argument (a :data:`LawCommand`;
``train_inverse`` passes :func:`mr_suspension_control.tuning.train_inverse.law_command`),
never by import.

Every split carries a SHA-256 hash of its arrays and its recipe
(:attr:`InverseDataset.data_hash`), stored with the trained weights.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
import hashlib
import json
from typing import Any, Callable, Sequence

from mr_common.progress import Progress
from mr_damper_plant import DamperParams, load_damper, load_quarter_car
from mr_damper_plant.roads import iso8608_road
from mr_damper_plant.spencer import damper_for
from mr_damper_plant.spencer_car import quarter_car_for
import numpy as np
from numpy.typing import NDArray

__all__ = [
    'INPUT_NAMES', 'OUTPUT_NAME', 'Scenario', 'DatasetRecipe', 'InverseDataset',
    'default_recipe', 'class_c_recipe', 'wide_recipe', 'RECIPES', 'DEFAULT_RECIPE',
    'held_random_current', 'generate_split', 'generate_dataset',
    'check_disjoint', 'combined_hash', 'road_class_scenarios', 'ROAD_CLASSES',
    'CLASS_SPEEDS_M_PER_S', 'INSTALLATION_RATIOS', 'LAW_RUNS', 'LawCommand',
]

#: Names (and units) of the three network inputs, in column order.
INPUT_NAMES = ('stroke_m', 'stroke_rate_m_per_s', 'force_N')
#: Name of the network output.
OUTPUT_NAME = 'current_A'
#: ISO 8608 classes the inverse must hold up on.
ROAD_CLASSES = 'ABCDE'
#: Speeds (m/s) of the per-class evaluation, the range the inverse must cover.
CLASS_SPEEDS_M_PER_S = (10.0, 20.0, 30.0)
#: Installation ratios of the data: the paper's 1.0 and the calibrated ~0.63.
INSTALLATION_RATIOS = (1.0, 0.63)
#: Force laws of the law-driven runs (names of the control package's law registry), the
#: recommended first.
LAW_RUNS = ('band_skyhook', 'fuzzy', 'fuzzy_full_range')
#: First road seed of the per-class evaluation runs (no recipe uses seeds from 5000 on).
CLASS_EVALUATION_SEED = 5000
#: ``law_command(scenario, damper, dt_s)``: the current commands of a law-driven run, as a
#: function ``command(k, measurement)`` of step k (A, one per plant of the batch).
LawCommand = Callable[['Scenario', Any, float], Callable[[int, Any], NDArray[np.float64]]]


@dataclass(frozen=True)
class Scenario:
    """
    One recorded run: an ISO 8608 road at a constant speed on one vehicle set-up.

    Attributes
    ----------
    road_class : str
        ISO 8608 class 'A'..'H'.
    speed_m_per_s : float
        Vehicle speed (m/s).
    installation_ratio : float
        Damper motion ratio of the quarter car (stroke = ratio * wheel travel).
    seed : int
        Road seed; the current signal uses a seed derived from it.
    law : str
        '' (default): random current levels (:func:`held_random_current`); a
        force law's name: that law in closed loop, its requests turned into current by
        the exact inverse (the ``law_command`` of :func:`generate_split`), so the data
        hold the requests the laws issue.

    """

    road_class: str
    speed_m_per_s: float
    installation_ratio: float
    seed: int
    law: str = ''


@dataclass(frozen=True)
class DatasetRecipe:
    """
    Everything that determines the data: the scenarios of each split and the signal.

    Attributes
    ----------
    train, validation, test : tuple of Scenario
        Runs of each split; their seeds must be disjoint.
    duration_s : float
        Length of every run (s).
    dt_s : float
        Sample time (s), the 1 kHz loop of the paper and the ROS graph.
    hold_range_s : (float, float)
        Range (s) of the uniformly drawn hold time of each random current level.

    """

    train: tuple[Scenario, ...]
    validation: tuple[Scenario, ...]
    test: tuple[Scenario, ...]
    duration_s: float = 30.0
    dt_s: float = 1e-3
    hold_range_s: tuple[float, float] = (0.010, 0.100)

    def to_mapping(self) -> dict:
        """Plain JSON-able form."""
        return asdict(self)


def _test_scenarios() -> tuple[Scenario, ...]:
    """Return the test runs of every recipe: centred on the paper's condition (C, 20 m/s)."""
    return tuple(Scenario(c, s, r, 3000 + i) for i, (c, s, r) in enumerate(
        (('C', 20.0, 1.0), ('C', 20.0, 0.63), ('C', 12.0, 1.0), ('C', 28.0, 0.63),
         ('B', 20.0, 1.0), ('D', 15.0, 0.63))))


def class_c_recipe(duration_s: float = 30.0) -> DatasetRecipe:
    """
    Return the first shipped model's recipe: class C mainly, 24 training, 6 validation runs.

    Parameters
    ----------
    duration_s : float
        Length of every run (s); 30 s gives 720 000 training samples.

    """
    train: list[Scenario] = []
    seed = 1000
    # Class C mainly (20 of 24 runs), at five speeds, both installation ratios.
    for speed in (10.0, 15.0, 20.0, 25.0, 30.0):
        for ratio in INSTALLATION_RATIOS:
            for _ in range(2):
                train.append(Scenario('C', speed, ratio, seed))
                seed += 1
    for road_class, speed in (('B', 20.0), ('D', 15.0)):
        for ratio in INSTALLATION_RATIOS:
            train.append(Scenario(road_class, speed, ratio, seed))
            seed += 1
    validation = tuple(Scenario(c, s, r, 2000 + i) for i, (c, s, r) in enumerate(
        (('C', 15.0, 1.0), ('C', 25.0, 0.63), ('C', 20.0, 1.0), ('C', 20.0, 0.63),
         ('B', 25.0, 1.0), ('D', 12.0, 0.63))))
    return DatasetRecipe(tuple(train), validation, _test_scenarios(), duration_s=float(duration_s))


def wide_recipe(duration_s: float = 15.0) -> DatasetRecipe:
    """
    Return the widened recipe: every class A-E at 10-30 m/s, both ratios, held and law currents.

    Training: 50 runs of random held currents (5 classes x 5 speeds x 2
    ratios) and 30 law-driven runs (5 classes x 10, 20, 30 m/s x 2 ratios,
    the force laws of :data:`LAW_RUNS` in turn, gains drawn by
    the law command). Validation: each class at 12 m/s, ratio 1.0, and at
    28 m/s, ratio 0.63, with held currents, and each class at 18 m/s with the
    recommended law. The test runs are those of :func:`class_c_recipe`, so the
    paper's figure stays comparable.

    Parameters
    ----------
    duration_s : float
        Length of every run (s); 15 s gives 1 200 000 training samples.

    """
    train: list[Scenario] = []
    seed = 1000
    for road_class in ROAD_CLASSES:
        for speed in (10.0, 15.0, 20.0, 25.0, 30.0):
            for ratio in INSTALLATION_RATIOS:
                train.append(Scenario(road_class, speed, ratio, seed))
                seed += 1
    for road_class in ROAD_CLASSES:
        for speed in CLASS_SPEEDS_M_PER_S:
            for ratio in INSTALLATION_RATIOS:
                train.append(Scenario(road_class, speed, ratio, seed,
                                      LAW_RUNS[(seed - 1000) % len(LAW_RUNS)]))
                seed += 1
    validation = []
    for road_class in ROAD_CLASSES:
        for speed, ratio in ((12.0, 1.0), (28.0, 0.63)):
            validation.append(Scenario(road_class, speed, ratio, 2000 + len(validation)))
    for road_class in ROAD_CLASSES:
        validation.append(Scenario(road_class, 18.0, 0.63, 2000 + len(validation),
                                   LAW_RUNS[0]))
    return DatasetRecipe(tuple(train), tuple(validation), _test_scenarios(),
                         duration_s=float(duration_s))


#: Dataset recipes by name; ``DEFAULT_RECIPE`` is the shipped model's.
RECIPES = {'class_c': class_c_recipe, 'wide': wide_recipe}
DEFAULT_RECIPE = 'wide'


def default_recipe(duration_s: float | None = None) -> DatasetRecipe:
    """
    Return the shipped model's recipe (:data:`DEFAULT_RECIPE`).

    Parameters
    ----------
    duration_s : float, optional
        Length of every run (s); None: the recipe's own default. Shorter runs
        give a quick data set for tests.

    """
    make = RECIPES[DEFAULT_RECIPE]
    return make() if duration_s is None else make(duration_s)


def road_class_scenarios(road_class: str) -> tuple[Scenario, ...]:
    """
    Return the per-class evaluation runs: each speed of :data:`CLASS_SPEEDS_M_PER_S`, both ratios.

    Seeds start at ``CLASS_EVALUATION_SEED + 100 * index of the class``, so
    they are disjoint from every recipe's and from each other class's.

    Parameters
    ----------
    road_class : str
        One of :data:`ROAD_CLASSES`.

    """
    if road_class not in ROAD_CLASSES:
        raise ValueError(f'road class must be one of {ROAD_CLASSES!r}, got {road_class!r}')
    seed = CLASS_EVALUATION_SEED + 100 * ROAD_CLASSES.index(road_class)
    runs = [(speed, ratio) for speed in CLASS_SPEEDS_M_PER_S for ratio in INSTALLATION_RATIOS]
    return tuple(Scenario(road_class, speed, ratio, seed + i)
                 for i, (speed, ratio) in enumerate(runs))


def held_random_current(n_steps: int, dt_s: float, hold_range_s: tuple[float, float],
                        current_max_A: float, rng: np.random.Generator) -> NDArray[np.float64]:
    """
    Random current levels, uniform in [0, I_max], each held for a random time.

    Parameters
    ----------
    n_steps : int
        Number of samples.
    dt_s : float
        Sample time (s).
    hold_range_s : (float, float)
        Hold time drawn uniformly (s), rounded to whole samples (at least one).
    current_max_A : float
        I_max (A).
    rng : numpy.random.Generator
        Source of the levels and hold times.

    Returns
    -------
    ndarray, shape (n_steps,)
        Current command (A) of every step.

    """
    lo, hi = (max(1, int(round(t / dt_s))) for t in hold_range_s)
    if hi < lo:
        raise ValueError(f'hold_range_s must be (low, high) with low <= high, got {hold_range_s}')
    current = np.empty(n_steps)
    k = 0
    while k < n_steps:
        hold = int(rng.integers(lo, hi + 1))
        current[k:k + hold] = rng.uniform(0.0, current_max_A)
        k += hold
    return current


@dataclass
class InverseDataset:
    """
    One split: time-ordered runs, every array of shape (n_runs, n_steps).

    Sample k of a run is the plant's measurement after step k: the current is
    the one in effect over that step, the force the forward model's answer to
    it, the stroke and stroke rate the state the step ended in.

    Attributes
    ----------
    stroke_m, stroke_rate_m_per_s, force_N, current_A, z : ndarray, shape (n_runs, n_steps)
        Stroke (m), stroke rate (m/s), damper force (N), current (A) and the
        Bouc-Wen hysteretic variable (for the force-tracking check).
    scenarios : tuple of Scenario
    dt_s : float
    recipe : dict
        The recipe mapping the split was made with.

    """

    stroke_m: NDArray[np.float64]
    stroke_rate_m_per_s: NDArray[np.float64]
    force_N: NDArray[np.float64]
    current_A: NDArray[np.float64]
    z: NDArray[np.float64]
    scenarios: tuple[Scenario, ...]
    dt_s: float
    recipe: dict = field(default_factory=dict)

    @property
    def n_runs(self) -> int:
        return int(self.stroke_m.shape[0])

    @property
    def n_steps(self) -> int:
        return int(self.stroke_m.shape[1])

    @property
    def n_samples(self) -> int:
        return self.n_runs * self.n_steps

    def inputs(self) -> NDArray[np.float64]:
        """Network inputs, shape (n_runs, n_steps, 3), columns :data:`INPUT_NAMES`."""
        return np.stack([self.stroke_m, self.stroke_rate_m_per_s, self.force_N], axis=-1)

    @property
    def data_hash(self) -> str:
        """SHA-256 (hex) of the arrays and the scenarios: changes when any sample does."""
        digest = hashlib.sha256()
        digest.update(json.dumps([asdict(s) for s in self.scenarios], sort_keys=True).encode())
        digest.update(repr(float(self.dt_s)).encode())
        for array in (self.stroke_m, self.stroke_rate_m_per_s, self.force_N, self.current_A):
            digest.update(np.ascontiguousarray(array, dtype='<f8').tobytes())
        return digest.hexdigest()


def generate_split(scenarios: Sequence[Scenario], duration_s: float, dt_s: float = 1e-3,
                   hold_range_s: tuple[float, float] = (0.010, 0.100),
                   damper_params: DamperParams | None = None,
                   law_command: LawCommand | None = None,
                   progress: Progress | None = None) -> InverseDataset:
    """
    Simulate the quarter car over every scenario and record the damper's samples.

    Runs with the same installation ratio are simulated as one batch. The
    quarter car is the project's default (``config/quarter_car.yaml``) with the
    scenario's installation ratio; the damper is ``damper_params`` (default:
    the paper's Table 2).

    Parameters
    ----------
    scenarios : sequence of Scenario
        The runs to simulate (road class, speed, installation ratio, seed).
    duration_s, dt_s : float
        Run length and sample time (s).
    hold_range_s : (float, float)
        Hold time range of the random current levels (s).
    damper_params : DamperParams, optional
        Damper of the plant; None: the paper's Table 2.
    law_command : LawCommand, optional
        The commands of the law-driven scenarios (needed only if one has ``law`` set).
    progress : Progress, optional
        Counts one unit per run simulated (:mod:`mr_common.progress`).

    Returns
    -------
    InverseDataset
        Arrays of shape (len(scenarios), round(duration_s / dt_s)).

    """
    scenarios = tuple(scenarios)
    if not scenarios:
        raise ValueError('generate_split needs at least one scenario')
    driven = sorted({s.law for s in scenarios if s.law})
    if driven and law_command is None:
        raise ValueError(f'law-driven runs ({", ".join(driven)}) need a law_command from the '
                         'control package (mr_suspension_control.tuning.train_inverse)')
    # Either model family (the YAML's ``model``), with its driver lag as the coil lag.
    damper = damper_for(load_damper() if damper_params is None else damper_params)
    n_steps = int(round(duration_s / dt_s))
    shape = (len(scenarios), n_steps)
    stroke, rate, force, current, z = (np.empty(shape) for _ in range(5))
    columns = (stroke, rate, force, current, z)
    held = [i for i, s in enumerate(scenarios) if not s.law]
    for ratio in sorted({scenarios[i].installation_ratio for i in held}):
        rows = [i for i in held if scenarios[i].installation_ratio == ratio]
        # The current's seed is derived from the road seed, so each run is reproducible alone.
        commands_t = np.ascontiguousarray(np.stack([held_random_current(
            n_steps, dt_s, hold_range_s, damper.current_max_A,
            np.random.default_rng([scenarios[i].seed, 8608])) for i in rows]).T)
        record = _record([scenarios[i] for i in rows], damper, duration_s, dt_s,
                         lambda k, m: commands_t[k])
        for column, target in enumerate(columns):
            target[rows] = record[:, column].T
        if progress is not None:
            progress.update(len(rows))
    for i in (i for i, s in enumerate(scenarios) if s.law):
        record = _record([scenarios[i]], damper, duration_s, dt_s,
                         law_command(scenarios[i], damper, dt_s))
        for column, target in enumerate(columns):
            target[i] = record[:, column, 0]
        if progress is not None:
            progress.update(1)
    return InverseDataset(stroke, rate, force, current, z, scenarios, float(dt_s))


def _record(scenarios: Sequence[Scenario], damper, duration_s: float, dt_s: float,
            command: Callable[[int, Any], NDArray[np.float64]]) -> NDArray[np.float64]:
    """
    Drive one batch of quarter cars (one installation ratio) and record every step.

    ``command(k, measurement)`` gives the current commands (A) of step k from
    the measurement the step starts from. Returns (n_steps, 5, batch): stroke,
    stroke rate, force, current in effect and z after each step.
    """
    n_steps = int(round(duration_s / dt_s))
    car = quarter_car_for(load_quarter_car(installation_ratio=scenarios[0].installation_ratio),
                          damper, batch=len(scenarios), dt_s=dt_s)
    roads_t = np.ascontiguousarray(np.stack([iso8608_road(
        s.road_class, s.speed_m_per_s, duration_s, dt_s, s.seed) for s in scenarios]).T)
    record = np.empty((n_steps, 5, len(scenarios)))  # time-major: one contiguous write a step
    m = car.measure()
    for k in range(n_steps):
        car.step(command(k, m), roads_t[k], roads_t[k + 1])
        m = car.measure()
        record[k] = (m.stroke, m.stroke_rate, m.damper_force, m.current, m.z)
    return record


def check_disjoint(recipe: DatasetRecipe) -> None:
    """Raise ValueError if two splits share a road seed (the test set must stay unseen)."""
    seeds = {name: {s.seed for s in getattr(recipe, name)}
             for name in ('train', 'validation', 'test')}
    for a, b in (('train', 'validation'), ('train', 'test'), ('validation', 'test')):
        shared = seeds[a] & seeds[b]
        if shared:
            raise ValueError(f'splits {a} and {b} share road seeds {sorted(shared)}')


def generate_dataset(recipe: DatasetRecipe | None = None,
                     damper_params: DamperParams | None = None,
                     law_command: LawCommand | None = None,
                     progress: Progress | None = None) -> dict[str, InverseDataset]:
    """
    All three splits of ``recipe`` (default :func:`default_recipe`).

    ``law_command`` as for :func:`generate_split` (a recipe with law-driven runs needs it);
    ``progress`` counts the runs of all three (its total grows by their number).

    Returns
    -------
    dict
        ``{'train': ..., 'validation': ..., 'test': ...}``.

    """
    recipe = default_recipe() if recipe is None else recipe
    check_disjoint(recipe)
    mapping = recipe.to_mapping()
    splits = {}
    if progress is not None:
        progress.add_total(sum(len(getattr(recipe, n)) for n in ('train', 'validation', 'test')))
    for name in ('train', 'validation', 'test'):
        if progress is not None:
            progress.stage(f'data: the {name} runs')
        split = generate_split(getattr(recipe, name), recipe.duration_s, recipe.dt_s,
                               recipe.hold_range_s, damper_params, law_command, progress)
        split.recipe = mapping
        splits[name] = split
    return splits


def combined_hash(splits: dict[str, InverseDataset]) -> str:
    """One SHA-256 (hex) over the hashes of all splits, in name order."""
    digest = hashlib.sha256()
    for name in sorted(splits):
        digest.update(f'{name}:{splits[name].data_hash};'.encode())
    return digest.hexdigest()
