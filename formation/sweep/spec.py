"""Sweep files: a base scenario, a list of seeds and a grid of dotted-key overrides.

```yaml
base: paper-line4.yaml          # scenario file, relative to this sweep file
seeds: [0, 1, 2, 3, 4]
grid:                           # full cross product of these values
  learner.lam: [0.0, 0.4, 0.8]
set:                            # optional: one value for every trial
  run.steps: 100000
```

`load_sweep(path)` reads it through `formation.yamlconfig` (file:line:column errors), checks every
dotted key against the `Scenario` schema (an unknown key is an error at its line) and resolves
every trial's scenario up front, so a value the scenario rejects is reported with its line, the
trial and the key before anything runs. Trial `i` of the cross product is
`base.with_overrides({**set, **combination, "run.seed": seed})` (then `--steps` as `run.steps`),
renamed `<base name>.<trial name>` so every trial has its own rerun recording id.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, StrictInt, StrictStr, ValidationError

from formation.scenario import Scenario, load_scenario
from formation.yamlconfig import ConfigError, load_yaml, node_at, validate

RESERVED_KEYS = {"run.seed": "list the seeds under `seeds:` instead", "name": "trials are named from their overrides"}
"""Dotted keys a sweep may not set, with the reason shown in the error."""


class SweepFile(BaseModel):
    """The raw sweep file (CONVENTIONS §7: unknown keys are errors)."""

    model_config = ConfigDict(extra="forbid", frozen=True, use_attribute_docstrings=True, populate_by_name=True)

    base: StrictStr
    """Scenario file every trial starts from, relative to the sweep file."""
    seeds: list[StrictInt] = Field(min_length=1)
    """Seeds (run.seed) each grid combination runs with."""
    grid: dict[StrictStr, Annotated[list[Any], Field(min_length=1)]] = Field(default_factory=dict)
    """Dotted scenario key -> values; the trials are the full cross product (times the seeds)."""
    fixed: dict[StrictStr, Any] = Field(default_factory=dict, alias="set")
    """Dotted scenario key -> one value applied to every trial (YAML key `set`)."""


@dataclass(frozen=True)
class Trial:
    """One run of the sweep: a grid combination with one seed."""

    name: str
    """Folder name, from the grid overrides and the seed (e.g. `lam=0.4_seed=0`)."""
    overrides: dict[str, Any]
    """The grid values of this trial, dotted key -> value, in grid order."""
    seed: int
    """run.seed of this trial."""
    scenario: Scenario
    """The fully resolved scenario the trial trains."""

    @property
    def group(self) -> str:
        """Name of the grid combination without the seed (what the summary averages over)."""
        return self.name.rsplit("_seed=", 1)[0] if self.overrides else "all"


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file and its trials."""

    path: Path
    """The sweep file."""
    base_path: Path
    """The base scenario file."""
    seeds: tuple[int, ...]
    """Seeds, in file order."""
    grid: dict[str, tuple[Any, ...]]
    """Dotted key -> values, in file order."""
    fixed: dict[str, Any]
    """The `set` section."""
    steps: int | None
    """`--steps`: run.steps of every trial, over `set` and `grid` (None = keep theirs)."""
    trials: tuple[Trial, ...] = field(repr=False)
    """Every trial: combinations in cross-product order, seeds innermost."""

    @property
    def name(self) -> str:
        return self.path.stem


def _where(root: yaml.Node, path: Path, loc: tuple[Any, ...], *, key: bool = False) -> str:
    mark = node_at(root, loc, key=key).start_mark
    return f"{path}:{mark.line + 1}:{mark.column + 1}"


def key_problem(dotted: str) -> str | None:
    """Why `dotted` is not a settable Scenario key (None if it is one)."""
    if dotted in RESERVED_KEYS:
        return f"{dotted} cannot be swept: {RESERVED_KEYS[dotted]}"
    model: type[BaseModel] | None = Scenario
    parts = dotted.split(".")
    for depth, part in enumerate(parts):
        if model is None:
            return f"{'.'.join(parts[:depth])} is a value, not a section: {dotted} does not exist"
        fields = model.model_fields
        if part not in fields:
            section = ".".join(parts[:depth]) or "the scenario"
            return f"unknown key {part!r} in {section} (known: {', '.join(fields)})"
        annotation = fields[part].annotation
        model = annotation if isinstance(annotation, type) and issubclass(annotation, BaseModel) else None
    return None


def format_value(value: Any) -> str:
    """A value as it appears in trial names: short, JSON-like, safe in file names."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, (int, float, str)):
        text = str(value)
    else:
        text = json.dumps(value, separators=(",", ":"), sort_keys=True)
    return re.sub(r"[^A-Za-z0-9.+-]", "_", text) or "_"


def short_labels(keys: list[str]) -> dict[str, str]:
    """Shortest dotted suffix of each key that no other key ends with (`learner.lam` -> `lam`)."""
    labels = {}
    for key in keys:
        parts = key.split(".")
        for n in range(1, len(parts) + 1):
            suffix = ".".join(parts[-n:])
            if not any(other != key and (other == suffix or other.endswith("." + suffix)) for other in keys):
                break
        labels[key] = suffix
    return labels


def trial_names(combos: list[dict[str, Any]], seeds: tuple[int, ...]) -> list[str]:
    """Folder names for the cross product of `combos` and `seeds` (seeds innermost), all distinct."""
    labels = short_labels(list(combos[0]) if combos else [])
    names = []
    for combo in combos:
        stem = "_".join(f"{labels[key]}={format_value(value)}" for key, value in combo.items())
        for seed in seeds:
            names.append(f"{stem}_seed={seed}" if stem else f"seed={seed}")
    if len(set(names)) < len(names):  # two values that only differ in unsafe characters
        names = [
            f"{name.rsplit('_seed=', 1)[0]}~{_digest(combo)}_seed={seed}"
            for name, (combo, seed) in zip(names, itertools.product(combos, seeds))
        ]
    return names


def _digest(value: Any) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True, default=str).encode()).hexdigest()[:6]


def _check_keys(spec: SweepFile, root: yaml.Node, path: Path) -> list[str]:
    errors = []
    for section, keys in (("grid", spec.grid), ("set", spec.fixed)):
        for key in keys:
            problem = key_problem(key)
            if problem:
                errors.append(f"{_where(root, path, (section, key), key=True)}: {section}.{key}: {problem}")
    for key in spec.grid.keys() & spec.fixed.keys():
        errors.append(f"{_where(root, path, ('set', key), key=True)}: set.{key}: also in grid; keep it in one of them")
    for key, values in spec.grid.items():
        seen: list[Any] = []
        for j, value in enumerate(values):
            if value in seen:
                errors.append(f"{_where(root, path, ('grid', key, j))}: grid.{key}[{j}]: duplicate value {value!r}")
            seen.append(value)
    seen_seeds: set[int] = set()
    for j, seed in enumerate(spec.seeds):
        if seed < 0:
            errors.append(f"{_where(root, path, ('seeds', j))}: seeds[{j}]: a seed is >= 0, got {seed}")
        if seed in seen_seeds:
            errors.append(f"{_where(root, path, ('seeds', j))}: seeds[{j}]: duplicate seed {seed}")
        seen_seeds.add(seed)
    return errors


def _blame(loc: tuple[Any, ...], overrides: dict[str, Any]) -> str | None:
    """The override key a scenario validation error at `loc` is about (None if none is)."""
    dotted = ".".join(str(part) for part in loc)
    for key in overrides:
        if dotted == key or dotted.startswith(key + ".") or key.startswith(dotted + "."):
            return key
    return None


def load_sweep(path: str | Path, *, steps: int | None = None) -> Sweep:
    """Read and validate a sweep file and resolve all its trials; raises ConfigError."""
    path = Path(path)
    data, root = load_yaml(path)
    spec = validate(SweepFile, data, root, path)
    errors = _check_keys(spec, root, path)
    if errors:
        raise ConfigError("\n".join(errors))
    base_path = (path.parent / spec.base).resolve()  # an absolute base stays as it is
    if not base_path.is_file():
        raise ConfigError(f"{_where(root, path, ('base',))}: base: no such scenario file {base_path}")
    base = load_scenario(base_path)
    keys = list(spec.grid)
    combos = [dict(zip(keys, values)) for values in itertools.product(*spec.grid.values())]
    fixed = dict(spec.fixed)
    forced = {} if steps is None else {"run.steps": steps}  # --steps wins over set and grid
    seeds = tuple(spec.seeds)
    names = trial_names(combos, seeds)
    trials, errors = [], []
    for k, combo in enumerate(combos):
        try:
            base.with_overrides({**fixed, **combo, **forced})
        except ValidationError as error:
            group = names[k * len(seeds)].rsplit("_seed=", 1)[0]
            errors.extend(_trial_errors(error, group, combo, spec, forced, root, path))
            continue
        for j, seed in enumerate(seeds):
            name = names[k * len(seeds) + j]
            overrides = {**fixed, **combo, **forced, "run.seed": seed, "name": f"{base.name}.{name}"}
            trials.append(Trial(name=name, overrides=combo, seed=seed, scenario=base.with_overrides(overrides)))
    if errors:
        raise ConfigError("\n".join(dict.fromkeys(errors)))
    grid = {key: tuple(values) for key, values in spec.grid.items()}
    return Sweep(path=path, base_path=base_path, seeds=seeds, grid=grid, fixed=fixed, steps=steps, trials=tuple(trials))


def _trial_errors(
    error: ValidationError, group: str, combo: dict[str, Any], spec: SweepFile, forced: dict[str, Any],
    root: yaml.Node, path: Path,
) -> list[str]:
    """One `file:line:col: trial T: key = value: field: message` line per scenario error of a combination."""
    lines = []
    values = {**combo, **spec.fixed, **forced}  # grid keys first: a cross-field error blames the swept one
    for item in error.errors():
        key = _blame(tuple(item["loc"]), values)
        if key in forced:
            where = f"--steps {forced[key]}"
        elif key in combo:
            where = _where(root, path, ("grid", key, spec.grid[key].index(combo[key])))
        elif key in spec.fixed:
            where = _where(root, path, ("set", key))
        else:
            where = f"{path}:1:1"
        field_name = ".".join(str(part) for part in item["loc"])
        label = f"{key} = {values[key]!r}" if key else "overrides"
        lines.append(f"{where}: trial {group}: {label}: {field_name}: {item['msg'].removeprefix('Value error, ')}")
    return lines
