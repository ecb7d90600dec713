"""Node parameters, declared up front from one table per node.

A core settings dataclass is the one source of its parameters: its fields
are declared with :func:`setting` (default, meaning, range), the node's table
takes them with :func:`params_of`, and the node builds the dataclass back
from the declared values with :func:`settings_from`. A default, a range or a
description is therefore written once, next to the code that uses it.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:
    from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
    from rclpy.node import Node


@dataclass(frozen=True)
class Param:
    """One node parameter: default, meaning, and (for numbers) its range."""

    name: str
    default: Any
    description: str
    min: float | None = None
    max: float | None = None
    read_only: bool = False
    choices: tuple[str, ...] = ()

    def descriptor(self) -> ParameterDescriptor:
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

        d = ParameterDescriptor(description=self.description, read_only=self.read_only)
        if self.choices:
            d.additional_constraints = "one of: " + ", ".join(self.choices)
        if self.min is not None and self.max is not None and not isinstance(self.default, list):
            if isinstance(self.default, bool):
                pass
            elif isinstance(self.default, int):
                d.integer_range = [IntegerRange(from_value=int(self.min), to_value=int(self.max), step=0)]
            elif isinstance(self.default, float):
                d.floating_point_range = [
                    FloatingPointRange(from_value=float(self.min), to_value=float(self.max), step=0.0)
                ]
        return d

    def coerce(self, value: Any) -> Any:
        """`value` as the declared type (raises ValueError naming the parameter).

        The declared default gives the type: a bool takes only true/false; a
        float any real number (an int becomes the float); an int an integral
        number (80.0 is 80; 80.5, inf and NaN are refused); a string a string;
        a list a list (or one number, taken as a one-element list) of numbers,
        or of strings when the default's are."""
        default = self.default
        if hasattr(value, "tolist"):
            value = value.tolist()
        if isinstance(default, list):
            items = list(value) if isinstance(value, (list, tuple)) else [value]
            if default and isinstance(default[0], str):
                if not all(isinstance(v, str) for v in items):
                    raise ValueError(f"parameter {self.name}={value!r} must be a list of strings")
                return items
            if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in items):
                raise ValueError(f"parameter {self.name}={value!r} must be a list of numbers")
            return [float(v) for v in items]
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise ValueError(f"parameter {self.name}={value!r} must be true or false")
            return value
        if isinstance(default, (int, float)):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"parameter {self.name}={value!r} must be a number")
            if isinstance(default, float):
                return float(value)
            if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
                raise ValueError(f"parameter {self.name}={value!r} must be a whole number")
            return int(value)
        if isinstance(default, str) and not isinstance(value, str):
            raise ValueError(f"parameter {self.name}={value!r} must be a string")
        return value

    def accept(self, value: Any) -> Any:
        """`value` as declared and inside the declared range, else ValueError
        with the reason (:meth:`coerce`, then :meth:`check`)."""
        value = self.coerce(value)
        reason = self.check(value)
        if reason:
            raise ValueError(f"parameter {reason}")
        return value

    def check(self, value: Any) -> str | None:
        """Reason why `value` is not acceptable, or None."""
        values = value if isinstance(value, (list, tuple)) else [value]
        if self.choices and any(v not in self.choices for v in values):
            return f"{self.name}={value!r} is not one of {list(self.choices)}"
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                continue
            if not math.isfinite(v):
                return f"{self.name}={value!r} is not finite"
            if self.min is not None and v < self.min:
                return f"{self.name}={value!r} is below its minimum {self.min}"
            if self.max is not None and v > self.max:
                return f"{self.name}={value!r} is above its maximum {self.max}"
        return None


def declare_parameters(node: Node, params: Sequence[Param]) -> dict[str, Any]:
    """Declare every parameter of `params` and return their values.

    Values given at start-up (``--ros-args -p`` or a params file) that are out
    of range raise ValueError with the parameter's name: a node refuses to
    start with an invalid configuration rather than run with a silent default.
    """
    from rcl_interfaces.msg import ParameterDescriptor

    values: dict[str, Any] = {}
    for p in params:
        default = p.default
        if isinstance(default, list) and not default:
            # An empty list has no type for rclpy: declare its type explicitly.
            from rclpy.exceptions import ParameterUninitializedException
            from rclpy.parameter import Parameter

            node.declare_parameter(p.name, Parameter.Type.DOUBLE_ARRAY, p.descriptor())
            try:
                value = node.get_parameter(p.name).value
            except ParameterUninitializedException:  # declared by type only and not given: empty
                value = None
            value = [] if value is None else list(value)
        else:
            # Descriptor ranges are enforced by rclpy at declare time too; check
            # ourselves first for a clearer message.
            # A float parameter takes an integer too (a params file's `1` for
            # 1.0): typed dynamically, then stored as the double it is.
            is_float = isinstance(default, float)
            node.declare_parameter(p.name, default, ParameterDescriptor(
                description=p.description, read_only=p.read_only,
                additional_constraints=p.descriptor().additional_constraints,
                dynamic_typing=isinstance(default, list) or is_float))
            value = node.get_parameter(p.name).value
            if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
                value = list(value)
            value = _as_declared(p, value)
            if is_float and isinstance(value, float) and not isinstance(node.get_parameter(p.name).value, float):
                from rclpy.parameter import Parameter

                node.set_parameters([Parameter(p.name, value=value)])
        reason = p.check(value)
        if reason:
            raise ValueError(f"parameter {reason}")
        values[p.name] = value
    return values


def _as_declared(p: Param, value: Any) -> Any:
    """An int where the table declares a float becomes that float; any other
    type mismatch is refused with the parameter's name."""
    default = p.default
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ValueError(f"parameter {p.name}={value!r} must be true or false")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"parameter {p.name}={value!r} must be a number")
        return float(value)
    return value


def parameter_guard(params: Sequence[Param], on_change: Callable[[dict[str, Any]], str | None] | None = None):
    """An on-set-parameters callback that rejects a value of the wrong type,
    out of range or not finite with a reason (shown by ``ros2 param set``;
    :meth:`Param.accept`) and hands accepted ones to `on_change` (which may
    itself return a rejection reason)."""
    from rcl_interfaces.msg import SetParametersResult

    table = {p.name: p for p in params}

    def callback(parameters) -> SetParametersResult:
        changes: dict[str, Any] = {}
        for prm in parameters:
            spec = table.get(prm.name)
            if spec is None:
                continue
            if spec.read_only:
                return SetParametersResult(successful=False, reason=f"{prm.name} is read-only")
            try:
                changes[prm.name] = spec.accept(prm.value)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        if on_change is not None and changes:
            reason = on_change(changes)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    return callback


def start_only(changes: Mapping[str, Any]) -> str:
    """The refusal of a change to parameters a node reads once, at start."""
    return (f"{', '.join(sorted(changes))}: read when the node starts; restart it with the new value "
            "(the running value stays)")


def start_only_guard(params: Sequence[Param]):
    """:func:`parameter_guard` of a node that reads its parameters once: a
    value is still checked against its declaration (the reason says what is
    wrong with it), then every change is refused with :func:`start_only`."""
    return parameter_guard(params, start_only)


_PARAM = "rehab_param"   # key of a settings field's metadata
T = TypeVar("T")


def setting(default: Any, description: str, min: float | None = None, max: float | None = None, *,
            choices: tuple[str, ...] = (), name: str = "") -> Any:
    """A settings dataclass field that is also a node parameter.

    ``name`` is the parameter's name when it differs from the field's. A tuple
    default is declared as a list parameter and given back as a tuple."""
    meta = {_PARAM: (description, min, max, tuple(choices), name)}
    return dataclasses.field(default=default, metadata=meta)


def params_of(cls: type, skip: Sequence[str] = ()) -> list[Param]:
    """The parameters of a settings dataclass's :func:`setting` fields, in field order."""
    out = []
    for f in dataclasses.fields(cls):
        if _PARAM not in f.metadata or f.name in skip:
            continue
        description, lo, hi, choices, name = f.metadata[_PARAM]
        default = list(f.default) if isinstance(f.default, tuple) else f.default
        out.append(Param(name or f.name, default, description, lo, hi, choices=choices))
    return out


def settings_from(cls: type[T], values: Mapping[str, Any], **overrides: Any) -> T:
    """The dataclass from declared parameter values (missing ones keep the
    field's default; tuples come back as tuples); ``overrides`` win."""
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if _PARAM not in f.metadata or f.name in overrides:
            continue
        key = f.metadata[_PARAM][4] or f.name
        if key not in values:
            continue
        value = values[key]
        if isinstance(f.default, tuple):
            value = tuple(value)
        elif isinstance(f.default, float) and not isinstance(value, bool):
            value = float(value)
        elif isinstance(f.default, int) and not isinstance(f.default, bool):
            value = int(value)
        kwargs[f.name] = value
    return cls(**kwargs, **overrides)


def accept_values(table: Mapping[str, Param], values: Mapping[str, Any]) -> dict[str, Any]:
    """Every value of `values` checked against its declaration in `table`
    (:meth:`Param.accept`); an undeclared name raises ValueError too."""
    out: dict[str, Any] = {}
    for name, value in values.items():
        spec = table.get(name)
        if spec is None:
            raise ValueError(f"unknown parameter '{name}'")
        out[name] = spec.accept(value)
    return out


def merged_params(classes: Sequence[type]) -> list[Param]:
    """The parameters of several settings dataclasses, each name once (in
    first-seen order). Two classes may share a field only with the same
    declaration (the shared mixin's): anything else raises ValueError."""
    table: dict[str, Param] = {}
    for cls in classes:
        for p in params_of(cls):
            if p.name in table and table[p.name] != p:
                raise ValueError(f"{cls.__name__} declares '{p.name}' differently: {p} vs {table[p.name]}")
            table.setdefault(p.name, p)
    return list(table.values())


class CheckedSettings:
    """Base of a settings dataclass whose :func:`setting` fields are checked
    against their own declarations when it is built (type, range,
    finiteness: :meth:`Param.accept`), so no path builds one out of range.
    A subclass with its own ``__post_init__`` calls ``super().__post_init__()``."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            if _PARAM not in f.metadata:
                continue
            description, lo, hi, choices, name = f.metadata[_PARAM]
            default = list(f.default) if isinstance(f.default, tuple) else f.default
            Param(name or f.name, default, description, lo, hi, choices=choices).accept(getattr(self, f.name))
