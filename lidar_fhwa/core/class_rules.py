"""The FHWA-CA class from axles and size, by a rule table a state can replace.

Axles closer than the tandem limit (96 in, 2.44 m: the federal and California definition)
join into one group; the group sizes front to rear (1-2-2 is a steer axle, a tandem drive,
a tandem trailer) and the gaps between the groups tell the units apart. Each rule names a
class and the ranges a vehicle must fall in; the first rule that matches gives the class.
The table lives in config (``config/class_rules.yaml``), not in code, because no public
decision table (LTPP Scheme F, Caltrans' rules) could be read here and a state will bring
its own (``../shared/FHWA.md``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lidar_fhwa.core.axles import Axles
from lidar_fhwa.core.errors import RuleTableError

TANDEM_MAX_M = 2.44
"""96 in: the federal and California limit of a tandem's axle spacing."""

Range = tuple[float, float]

SHORTFALL = {'length_m': 0.1, 'width_m': 1.0, 'height_m': 1.0, 'lead_height_m': 1.0}
"""How far below a rule's lower end, as a share of it, :meth:`ClassRule.allows` still allows a
size; above the upper end, not at all. A model is seldom larger than its vehicle, often
smaller: a roof a low sensor does not see, a far side (any height or width short), an end
hidden by traffic; and a rule's lower end is drawn to keep rules apart in matching, not to
say what a class can be. On 560 balanced passes (seed 14) the DNN was sure of cars for five
SUVs taller than any car rule allows, and sure and right of buses for six school buses
(9.8-10.4 m) shorter than the 2-axle bus rule's 10.5 m, which made them 6-tyre trucks; a
coach whose roof went unseen measured 3.03 m tall, under the coach rule's 3.2 m (seed 11).
Lengths keep their lower ends, 10 % short: with none, a 10.6 m car and trailer, seven axles
misread, went out as a 7-axle multi-trailer (Class 13, from 20 m; heavy occlusion, seed 1).
The lead vehicle's height is tested where two axles or more were read: the DNN was sure of
cars for pickups towing (seeds 11 and 14)."""


@dataclass(frozen=True)
class VehicleMeasures:
    """What a rule can test: the axles and the model's size.

    Attributes:
        axles: Axles front to rear.
        length_m: Model length [m].
        width_m: Model width [m].
        height_m: Model height above the road [m].
        lead_height_m: Height of the model ahead of its second axle [m]: the towing
            vehicle's own height, which a taller trailer behind does not hide.

    """

    axles: Axles
    length_m: float
    width_m: float
    height_m: float
    lead_height_m: float


@dataclass(frozen=True)
class ClassRule:
    """One class's ranges; a field left None is not tested.

    Attributes:
        fhwa_class: The class given when the rule matches (1..14).
        name: What the rule describes, for a person reading the table.
        axles: Range of the axle count (both ends included).
        groups: Axle-group sizes front to rear, exactly.
        spacings_m: Per axle spacing, front to rear, a range [m]; the count must match.
        gaps_m: Per gap between groups, front to rear, a range [m]; the count must match.
        length_m, width_m, height_m, lead_height_m: Ranges of the model's size [m].

    """

    fhwa_class: int
    name: str
    axles: Range | None = None
    groups: tuple[int, ...] | None = None
    spacings_m: tuple[Range, ...] | None = None
    gaps_m: tuple[Range, ...] | None = None
    length_m: Range | None = None
    width_m: Range | None = None
    height_m: Range | None = None
    lead_height_m: Range | None = None

    def allows_axle_count(self, count: int) -> bool:
        """Whether a vehicle with ``count`` axles could match, whatever its spacings and
        size (a rule that tests no axles allows any count)."""
        return ((self.axles is None or _within(count, self.axles))
                and (self.groups is None or sum(self.groups) == count)
                and (self.spacings_m is None or len(self.spacings_m) + 1 == count))

    def allows(self, measures: VehicleMeasures) -> bool:
        """Whether this rule's class could be the vehicle measured: its axle count where two
        or more were read, and its size within the rule's, or short of it by no more than
        :data:`SHORTFALL`. Spacings are left to whoever judges the class."""
        count = measures.axles.count
        # The lead height is measured ahead of the second axle; with fewer read, it is the
        # whole model's height.
        return ((count < 2 or self.allows_axle_count(count))
                and all((bounds := getattr(self, k)) is None
                        or (1 - short) * bounds[0] <= getattr(measures, k) <= bounds[1]
                        for k, short in SHORTFALL.items()
                        if count >= 2 or k != 'lead_height_m'))

    def matches(self, measures: VehicleMeasures, tandem_max_m: float) -> bool:
        axles = measures.axles
        groups, gaps = axle_groups(axles.spacings_m, tandem_max_m)
        sizes = {'length_m': measures.length_m, 'width_m': measures.width_m,
                 'height_m': measures.height_m, 'lead_height_m': measures.lead_height_m}
        return ((self.axles is None or _within(axles.count, self.axles))
                and (self.groups is None or groups == self.groups)
                and (self.spacings_m is None or _all_within(axles.spacings_m, self.spacings_m))
                and (self.gaps_m is None or _all_within(gaps, self.gaps_m))
                and all(getattr(self, k) is None or _within(v, getattr(self, k))
                        for k, v in sizes.items()))


@dataclass(frozen=True)
class RuleTable:
    """Rules in order: the first that matches gives the class."""

    rules: tuple[ClassRule, ...]
    tandem_max_m: float = TANDEM_MAX_M

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> RuleTable:
        """A table from its YAML form (``config/class_rules.yaml``).

        Raises:
            RuleTableError: Naming the rule and field that is malformed.

        """
        if not isinstance(data, Mapping) or not isinstance(data.get('rules'), list):
            msg = 'a class rule table is a mapping with a list under "rules"'
            raise RuleTableError(msg)
        unknown = set(data) - {'rules', 'tandem_max_m'}
        if unknown:
            msg = f'unknown keys in the rule table: {sorted(unknown)}'
            raise RuleTableError(msg)
        tandem = _number(data.get('tandem_max_m', TANDEM_MAX_M), 'tandem_max_m')
        if not tandem > 0:
            msg = f'tandem_max_m must be > 0, got {tandem!r}'
            raise RuleTableError(msg)
        rules = tuple(_rule(item, k) for k, item in enumerate(data['rules'], 1))
        if not rules:
            msg = 'the rule table has no rules'
            raise RuleTableError(msg)
        return cls(rules, tandem)

    def classify(self, measures: VehicleMeasures) -> ClassRule | None:
        """The first rule the vehicle matches, None if none does."""
        return next((r for r in self.rules if r.matches(measures, self.tandem_max_m)), None)

    def allows(self, fhwa_class: int, measures: VehicleMeasures) -> bool:
        """Whether some rule of ``fhwa_class`` allows the vehicle measured
        (:meth:`ClassRule.allows`)."""
        return any(r.fhwa_class == fhwa_class and r.allows(measures) for r in self.rules)


def load_rule_table(path: str | Path) -> RuleTable:
    """Read a rule table from YAML.

    Raises:
        RuleTableError: If the file cannot be read or parsed, or the table is malformed.

    """
    import yaml  # noqa: PLC0415 (only where a table is loaded)

    try:
        data = yaml.safe_load(Path(path).read_text(encoding='utf-8'))
    except (OSError, yaml.YAMLError) as error:
        msg = f'cannot read the class rule table {path}: {error}'
        raise RuleTableError(msg) from error
    try:
        return RuleTable.from_mapping(data)
    except RuleTableError as error:
        msg = f'{path}: {error}'
        raise RuleTableError(msg) from error


def axle_groups(spacings_m: Sequence[float], tandem_max_m: float = TANDEM_MAX_M,
                ) -> tuple[tuple[int, ...], tuple[float, ...]]:
    """Group sizes front to rear, and the gaps between the groups [m].

    No spacings (one axle, or none) is one group of one, or none.
    """
    if not spacings_m:
        return (), ()
    sizes, gaps = [1], []
    for spacing in spacings_m:
        if spacing <= tandem_max_m:
            sizes[-1] += 1
        else:
            sizes.append(1)
            gaps.append(float(spacing))
    return tuple(sizes), tuple(gaps)


_RANGE_FIELDS = ('axles', 'length_m', 'width_m', 'height_m', 'lead_height_m')
_FIELDS = {'class', 'name', 'groups', 'spacings_m', 'gaps_m', *_RANGE_FIELDS}


def _rule(item: object, index: int) -> ClassRule:
    if not isinstance(item, Mapping):
        msg = f'rule {index} is not a mapping: {item!r}'
        raise RuleTableError(msg)
    where = f'rule {index} ({item.get("name", "unnamed")})'
    unknown = set(item) - _FIELDS
    if unknown:
        msg = f'{where}: unknown fields {sorted(unknown)}; known: {sorted(_FIELDS)}'
        raise RuleTableError(msg)
    fhwa_class = item.get('class')
    if not isinstance(fhwa_class, int) or isinstance(fhwa_class, bool) or not 1 <= fhwa_class <= 14:
        msg = f'{where}: class must be 1..14, got {fhwa_class!r}'
        raise RuleTableError(msg)
    fields: dict[str, Any] = {k: _range(item[k], f'{where}: {k}')
                              for k in _RANGE_FIELDS if k in item}
    if isinstance(item.get('axles'), int):
        fields['axles'] = (item['axles'], item['axles'])
    if 'groups' in item:
        groups = item['groups']
        if not (isinstance(groups, list) and groups
                and all(isinstance(g, int) and not isinstance(g, bool) and g >= 1
                        for g in groups)):
            msg = f'{where}: groups must be a list of group sizes >= 1, got {groups!r}'
            raise RuleTableError(msg)
        fields['groups'] = tuple(groups)
    for key in ('spacings_m', 'gaps_m'):
        if key in item:
            ranges = item[key]
            if not isinstance(ranges, list) or not ranges:
                msg = f'{where}: {key} must be a list of [min, max], got {ranges!r}'
                raise RuleTableError(msg)
            fields[key] = tuple(_range(r, f'{where}: {key}[{k}]') for k, r in enumerate(ranges))
    return ClassRule(fhwa_class, str(item.get('name', '')), **fields)


def _range(value: object, where: str) -> Range:
    if isinstance(value, int) and not isinstance(value, bool):
        return (float(value), float(value))
    if not (isinstance(value, list) and len(value) == 2):
        msg = f'{where} must be [min, max], got {value!r}'
        raise RuleTableError(msg)
    low, high = (_number(v, where) for v in value)
    if not low <= high:
        msg = f'{where}: min {low} is above max {high}'
        raise RuleTableError(msg)
    return (low, high)


def _number(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value:
        msg = f'{where} must be a number, got {value!r}'
        raise RuleTableError(msg)
    return float(value)


def _within(value: float, bounds: Range) -> bool:
    return bounds[0] <= value <= bounds[1]


def _all_within(values: Sequence[float], ranges: Sequence[Range]) -> bool:
    return len(values) == len(ranges) and all(
        _within(v, r) for v, r in zip(values, ranges, strict=True))
