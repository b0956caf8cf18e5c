"""How a setting is declared: once, on a field of the core's frozen dataclass.

A setting of the file contract (planner, guidance, estimator, sensors) is a field of one
of the core's frozen parameter dataclasses, declared with :func:`setting`::

    fap_time_s: float = setting(0.0, unit="s", ge=0.0, le=600.0, disperse=True)

The declaration carries everything the rest is derived from (docs/architecture.md,
"Where a setting is declared"): the type (the field's annotation), the default, the unit,
the bounds a file may give (``ge``/``gt``/``le``/``lt``), the allowed values of a text
field (``choices``), whether a campaign may disperse it (``disperse``: a range drawn per
run), and its documentation (``doc``; default: the field's entry in the dataclass's
``Attributes`` docstring section, so the text is written once there).  From it
:mod:`foilpath.scenario` and :mod:`foilpath.campaign.spec` build their pydantic models
(field names, defaults, bounds, JSON Schema), :mod:`foilpath.settings_catalog` writes the
docs tables, and a test keeps them in agreement.

This module is plain Python (no pydantic): the numerical core imports it.  The bounds are
those of the *file contract*; the core's own ``__post_init__`` checks are unchanged.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import re
import types
import typing
from dataclasses import dataclass

_KEY = "foilpath.setting"


@dataclass(frozen=True)
class Setting:
    """One declared setting (read with :func:`settings_of`).

    Attributes
    ----------
    name : str
        The dataclass field's name.
    type : type
        ``float``, ``int``, ``bool`` or ``str``.
    nullable : bool
        None is a value of the setting (``float | None``).
    default
        The dataclass default.
    unit : str
        SI unit ("m", "s", "m/s", "rad", "deg", "Hz", "1/m", ...); "" for none.
    doc : str
        What it is (one paragraph).
    ge, gt, le, lt : float or None
        Bounds a file may give.
    choices : tuple or None
        Allowed values of a text setting, the default first or not.
    disperse : bool
        A campaign may give a range ``{min, max}`` drawn per run.
    explicit : bool
        In the scenario's override blocks (``planner``, ``guidance``) the field states
        its default instead of null (``guidance.method``, ``mpc_horizon_s``, ``profile``).
    """

    name: str
    type: type
    nullable: bool
    default: typing.Any
    unit: str = ""
    doc: str = ""
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    choices: tuple | None = None
    disperse: bool = False
    explicit: bool = False

    def bounds(self) -> dict:
        """The bounds given, as keyword arguments (``{"gt": 0.0, "le": 600.0}``)."""
        return {k: getattr(self, k) for k in ("ge", "gt", "le", "lt")
                if getattr(self, k) is not None}

    def range_text(self) -> str:
        """The bounds as an interval ("(0, 600]", "[0, ∞)"), or the choices."""
        if self.choices is not None:
            return " \\| ".join(f"`{c}`" for c in self.choices)
        if self.type is bool:
            return "true \\| false"
        lo = (f"[{_num(self.ge)}" if self.ge is not None else
              f"({_num(self.gt)}" if self.gt is not None else "(-∞")
        hi = (f"{_num(self.le)}]" if self.le is not None else
              f"{_num(self.lt)})" if self.lt is not None else "∞)")
        return f"{lo}, {hi}"


def _num(v: float) -> str:
    """A bound as people write it (1000000, not 1e+06)."""
    return f"{int(v)}" if float(v).is_integer() and abs(v) < 1e12 else f"{v:g}"


def setting(default, *, unit: str = "", doc: str = "", ge: float | None = None,
            gt: float | None = None, le: float | None = None, lt: float | None = None,
            choices: tuple | None = None, disperse: bool = False, explicit: bool = False):
    """A dataclass field declaring a setting (module docstring); ``default`` is the
    field's default."""
    meta = {"unit": unit, "doc": doc, "ge": ge, "gt": gt, "le": le, "lt": lt,
            "choices": None if choices is None else tuple(choices), "disperse": disperse,
            "explicit": explicit}
    if choices is not None and default is not None and default not in choices:
        raise ValueError(f"default {default!r} is not one of {choices}")
    return dataclasses.field(default=default, metadata={_KEY: meta})


def _base_type(tp) -> tuple[type, bool]:
    """(leaf type, nullable) of a field annotation (``float``, ``float | None``)."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) != 1:
            raise TypeError(f"a setting has one type, got {tp}")
        return args[0], True
    return tp, False


@functools.cache
def attribute_docs(dc: type) -> dict[str, str]:
    """Text of each entry of a numpy-style ``Attributes`` section of ``dc``'s docstring
    (``"a, b : float"`` entries give both names the same text), joined on one line."""
    doc = inspect.cleandoc(dc.__doc__ or "")
    m = re.search(r"^Attributes\n-+\n(.*?)(?=^\S.*\n-+\n|\Z)", doc, re.S | re.M)
    if not m:
        return {}
    out: dict[str, str] = {}
    names: list[str] = []
    lines: list[str] = []

    def flush():
        for n in names:
            out[n] = re.sub(r"\s+", " ", " ".join(lines)).strip()

    for line in m.group(1).splitlines():
        if line and not line[0].isspace():
            flush()
            head = line.split(" : ")[0]
            names, lines = [n.strip() for n in head.split(",")], []
        elif line.strip():
            lines.append(line)
    flush()
    return out


@functools.cache
def settings_of(dc: type) -> tuple[Setting, ...]:
    """The declared settings of dataclass ``dc``, in field order (fields declared without
    :func:`setting`, such as nested groups, are left out)."""
    hints = typing.get_type_hints(dc)
    docs = attribute_docs(dc)
    out = []
    for f in dataclasses.fields(dc):
        meta = f.metadata.get(_KEY)
        if meta is None:
            continue
        tp, nullable = _base_type(hints[f.name])
        if tp not in (float, int, bool, str):
            raise TypeError(f"{dc.__name__}.{f.name}: a setting is float, int, bool or str")
        meta = dict(meta)
        meta["doc"] = meta["doc"] or docs.get(f.name, "")
        if not meta["doc"]:
            raise ValueError(f"{dc.__name__}.{f.name}: no doc= and no docstring entry")
        out.append(Setting(name=f.name, type=tp, nullable=nullable, default=f.default,
                           **meta))
    return tuple(out)
