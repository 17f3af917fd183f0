"""Campaign files: many runs of one base over seeds and varied parameters, validated strictly.

A campaign is a YAML file (shipped ones live in ``spacecraft_nodes/campaigns/``)::

    name: sse_bias
    description: ...
    base: sse_rate_gyro_attack        # a shipped scenario name or a path (runner core: an experiment)
    runner: in-process                # in-process | multi-process | core
    seeds: [1, 2, 3]                  # or {first: 1, count: 10}
    seed: 0                           # the campaign seed: the random dispersions are drawn from it
    vary:
      grid: {sensor_attacks.0.bias_deg_s: [0.05, 1.0]}     # cartesian product, dotted keys
      list: [{link.uplink.drop_probability: 0.1}, ...]     # explicit override sets
      random: {count: 50, params: {plant.inertia_kg_m2.0: {uniform: [9.0, 11.0]}}}
    metrics: [secure_estimation.decoded_correct_fraction, ...]  # dotted paths into analyze --json
    retention: {bags: keep | thin | drop}
    run_timeout_s: 600                # a run still going after this long is ended and marked failed

:func:`expand` turns it into one :class:`RunSpec` per (parameter point, seed): the parameter points
are the product of the three ``vary`` axes (the grid's cartesian product, the list's sets, the
random draws; an absent axis contributes one empty set), and every point runs once per seed.
Runs are numbered point-major: the seeds of one point are consecutive.

Validation is strict: an unknown key, a wrong type or a missing file raises :class:`CampaignError`
with one line naming the field, e.g.::

    campaign error: my.yaml: seeds.count: Input should be greater than or equal to 1 (got 0)
"""
from __future__ import annotations

import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
import yaml
from pydantic import Discriminator, Field, Tag, ValidationError, model_validator

from spacecraft_nodes.errors import SpacecraftNodesError
from spacecraft_nodes.scenario_base import Strict, one_line_error, shipped_file, shipped_names

__all__ = ['CampaignError', 'CampaignSpec', 'RunSpec', 'SeedRange', 'Vary', 'RandomVary',
           'Retention', 'load_campaign', 'expand', 'shipped_campaigns', 'resolve_campaign_path',
           'RUNNERS', 'MAX_RUNS']

RUNNERS = ('in-process', 'multi-process', 'core')
MAX_RUNS = 100_000
_Key = Annotated[str, Field(min_length=1, max_length=200, pattern=r'^[^.\s]+(\.[^.\s]+)*$')]
_Seed = Annotated[int, Field(ge=0, le=2**63 - 1)]


class CampaignError(SpacecraftNodesError):
    """A campaign file, its out directory or a run index a user must correct (one line)."""


class SeedRange(Strict):
    """``count`` consecutive seeds from ``first``."""

    first: _Seed = 0
    count: Annotated[int, Field(ge=1, le=MAX_RUNS)]


class Uniform(Strict):
    """Drawn uniformly from ``[low, high)``."""

    uniform: Annotated[list[Annotated[float, Field(allow_inf_nan=False)]], Field(min_length=2, max_length=2)]

    @model_validator(mode='after')
    def _ordered(self):
        if not self.uniform[0] < self.uniform[1]:
            raise ValueError(f'uniform: expected [low, high] with low < high, got {self.uniform}')
        return self

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(*self.uniform))


class Normal(Strict):
    """Drawn from the normal distribution ``[mean, standard deviation]``."""

    normal: Annotated[list[Annotated[float, Field(allow_inf_nan=False)]], Field(min_length=2, max_length=2)]

    @model_validator(mode='after')
    def _positive_sigma(self):
        if not self.normal[1] > 0:
            raise ValueError(f'normal: expected [mean, sigma] with sigma > 0, got {self.normal}')
        return self

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.normal(*self.normal))


class Choice(Strict):
    """One of the listed values, each equally likely."""

    choice: Annotated[list[Any], Field(min_length=1)]

    def draw(self, rng: np.random.Generator):
        return self.choice[int(rng.integers(len(self.choice)))]


def _distribution_kind(v) -> str | None:
    if isinstance(v, dict):
        kinds = [k for k in ('uniform', 'normal', 'choice') if k in v]
        return f'<{kinds[0]}>' if len(kinds) == 1 else None
    return {Uniform: '<uniform>', Normal: '<normal>', Choice: '<choice>'}.get(type(v))


Distribution = Annotated[Union[Annotated[Uniform, Tag('<uniform>')], Annotated[Normal, Tag('<normal>')],
                               Annotated[Choice, Tag('<choice>')]],
                         Discriminator(_distribution_kind, custom_error_type='distribution',
                                       custom_error_message='expected one of {uniform: [low, high]}, '
                                                            '{normal: [mean, sigma]}, {choice: [...]}')]
_TAGS = ('<uniform>', '<normal>', '<choice>', '<list>', '<range>')


class RandomVary(Strict):
    """``count`` parameter sets, each value drawn from its distribution with the campaign seed."""

    count: Annotated[int, Field(ge=1, le=MAX_RUNS)]
    params: Annotated[dict[_Key, Distribution], Field(min_length=1)]


class Vary(Strict):
    """What changes from run to run (see the module docstring for how the axes combine)."""

    grid: dict[_Key, Annotated[list[Any], Field(min_length=1)]] = {}
    sets: list[dict[_Key, Any]] = Field(default=[], alias='list')
    random: RandomVary | None = None

    @model_validator(mode='after')
    def _keys_on_one_axis(self):
        axes = {'grid': set(self.grid), 'random': set(self.random.params) if self.random else set(),
                'list': set().union(*self.sets)}
        for (a, ka), (b, kb) in itertools.combinations(axes.items(), 2):
            if ka & kb:
                raise ValueError(f'{sorted(ka & kb)[0]} is varied by both {a} and {b}; vary each key on one axis')
        return self


class Retention(Strict):
    """What is kept of each run's bag: ``keep`` every bag, ``drop`` every bag, ``thin`` the bags of
    failed runs and of the first seed of every parameter point (one example trajectory each)."""

    bags: Literal['keep', 'thin', 'drop'] = 'drop'


class CampaignSpec(Strict):
    """A validated campaign file (see the module docstring)."""

    name: Annotated[str, Field(min_length=1, max_length=200, pattern=r'^[A-Za-z0-9_.+-]+$')]
    description: str = ''
    base: Annotated[str, Field(min_length=1)]
    runner: Literal['in-process', 'multi-process', 'core'] = 'in-process'
    seeds: Annotated[Union[Annotated[list[_Seed], Field(min_length=1, max_length=MAX_RUNS), Tag('<list>')],
                           Annotated[SeedRange, Tag('<range>')]],
                     Discriminator(lambda v: '<range>' if isinstance(v, (dict, SeedRange)) else '<list>')] = [0]
    seed: _Seed = 0
    vary: Vary = Vary()
    metrics: list[_Key] = []
    retention: Retention = Retention()
    run_timeout_s: Annotated[float, Field(gt=0.0, le=7 * 86400.0)] = 3600.0
    source_dir: str = Field(default='', exclude=True)

    @model_validator(mode='after')
    def _distinct_columns(self):
        taken = {'run', 'seed', 'status', 'error', *self.param_names()}
        for m in self.metrics:
            if m in taken:
                raise ValueError(f'metrics: {m!r} would be a second column of that name in the results '
                                 f'table (run, seed, status, error and the varied keys are columns already)')
        if len(set(self.metrics)) != len(self.metrics):
            raise ValueError('metrics: a metric is listed twice')
        return self

    @model_validator(mode='after')
    def _bounded(self):
        if len(self.seed_list()) != len(set(self.seed_list())):
            raise ValueError('seeds: a seed is listed twice')
        if self.run_count() > MAX_RUNS:
            raise ValueError(f'the campaign has {self.run_count()} runs, more than {MAX_RUNS}; split it')
        return self

    def run_count(self) -> int:
        """How many runs :func:`expand` gives (points times seeds)."""
        n = len(self.seed_list())
        for values in self.vary.grid.values():
            n *= len(values)
        return n * max(len(self.vary.sets), 1) * (self.vary.random.count if self.vary.random else 1)

    def seed_list(self) -> list[int]:
        """The run seeds, in order."""
        if isinstance(self.seeds, SeedRange):
            return list(range(self.seeds.first, self.seeds.first + self.seeds.count))
        return list(self.seeds)

    def param_names(self) -> list[str]:
        """Every varied key, in the order of the file (grid, list, random)."""
        names = list(self.vary.grid)
        for item in self.vary.sets:
            names.extend(k for k in item if k not in names)
        if self.vary.random:
            names.extend(self.vary.random.params)
        return names

    def base_ref(self) -> str:
        """``base`` as given, or as a path relative to the campaign file when it names a file there."""
        if self.runner != 'core' and self.source_dir:
            candidate = Path(self.source_dir) / self.base
            if candidate.is_file():
                return str(candidate)
        return self.base

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.model_dump(mode='json', by_alias=True), sort_keys=False)


@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign: its index, its seed and the overrides of its parameter point.

    ``point`` numbers the parameter point (runs with the same ``point`` differ only in ``seed``);
    ``first_seed`` is true for the point's first seed (what ``retention: thin`` keeps).
    """

    index: int
    seed: int
    overrides: dict = field(default_factory=dict)
    point: int = 0
    first_seed: bool = True

    def to_dict(self) -> dict:
        return {'index': self.index, 'seed': self.seed, 'overrides': dict(self.overrides),
                'point': self.point, 'first_seed': self.first_seed}

    @classmethod
    def from_dict(cls, d: dict) -> 'RunSpec':
        return cls(int(d['index']), int(d['seed']), dict(d['overrides']), int(d.get('point', 0)),
                   bool(d.get('first_seed', True)))


def _points(spec: CampaignSpec) -> list[dict]:
    grid = [dict(zip(spec.vary.grid, values)) for values in itertools.product(*spec.vary.grid.values())]
    sets = [dict(s) for s in spec.vary.sets] or [{}]
    draws = [{}]
    if spec.vary.random is not None:
        rng = np.random.default_rng(spec.seed)
        names = list(spec.vary.random.params)
        draws = [{k: spec.vary.random.params[k].draw(rng) for k in names}
                 for _ in range(spec.vary.random.count)]
    return [{**g, **s, **d} for g in grid for s in sets for d in draws]


def expand(spec: CampaignSpec) -> list[RunSpec]:
    """Every run of ``spec``, numbered from 0: parameter points in order, each over every seed.

    Pure: the same spec always gives the same runs (random draws come from ``spec.seed``).
    """
    runs = []
    for p, point in enumerate(_points(spec)):
        for j, seed in enumerate(spec.seed_list()):
            runs.append(RunSpec(len(runs), seed, point, p, j == 0))
    return runs


def shipped_campaigns() -> list[str]:
    return shipped_names('campaigns')


def resolve_campaign_path(name_or_path: str | Path) -> Path:
    """A path to an existing file, or the name of a shipped campaign (``sse_bias``)."""
    path = shipped_file('campaigns', name_or_path)
    if path is None:
        raise CampaignError(f'campaign error: {name_or_path}: no such file, and no shipped campaign of '
                            f'that name (shipped: {", ".join(shipped_campaigns())})')
    return path


def _plain(value):
    """YAML-loaded values as JSON-safe plain data (tuples to lists), or a CampaignError."""
    try:
        return json.loads(json.dumps(value, allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise CampaignError(f'campaign error: a value is not plain data ({exc})') from None


def load_campaign(name_or_path: str | Path) -> CampaignSpec:
    """Read and validate a campaign file; raise :class:`CampaignError` with one line."""
    if isinstance(name_or_path, CampaignSpec):
        return name_or_path
    path = resolve_campaign_path(name_or_path)
    source = path.name
    try:
        raw = yaml.safe_load(path.read_text(encoding='utf-8'))
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f': line {mark.line + 1}' if mark else ''
        problem = ' '.join(str(getattr(exc, 'problem', None) or exc).split())
        raise CampaignError(f'campaign error: {source}{where}: not valid YAML ({problem})') from None
    except UnicodeDecodeError as exc:
        raise CampaignError(f'campaign error: {source}: not UTF-8 text (byte {exc.start})') from None
    except OSError as exc:
        raise CampaignError(f'campaign error: {source}: cannot read it ({exc.strerror or exc})') from None
    if not isinstance(raw, dict):
        raise CampaignError(f'campaign error: {source}: expected a mapping of fields at the top level')
    if 'source_dir' in raw:
        raise CampaignError(f'campaign error: {source}: source_dir: unknown field')
    raw = _plain(raw)
    try:
        return CampaignSpec.model_validate({**raw, 'source_dir': str(path.parent.resolve())})
    except ValidationError as exc:
        raise CampaignError(one_line_error(exc, f'campaign error: {source}: ', _TAGS, more=True)) from None
