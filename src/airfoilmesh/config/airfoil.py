"""The config of ``generate`` and ``run`` for airfoil elements: the elements, the mesh sizes, the far field,
the boundary layers and the study, every key checked; a ``[passage]`` table makes it a passage's config."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..cases.flow import Flow
from ..errors import ConfigError, GeometryError, InputError, quote
from ..generate import LayerSpec, MeshSpec
from ..generate.spec import CIRCLE_GROUP, FARFIELD_GROUPS, FARFIELD_SHAPES
from ..geometry import NACA_POINTS, AirfoilElement, CircleCurve, three_element
from ..geometry.presets import THREE_ELEMENT
from ._tables import (
    NUMBER,
    check_keys,
    get_table,
    get_value,
    key_name,
    named_as,
    number_pair,
    parse_toml,
    read_text,
    toml_value,
)
from .flow import parse_flow
from .passage import PassageConfig, parse_passage_config, passage_config_toml

__all__ = ["Config", "Spot", "StudySpec", "parse_config", "load_config", "preset_config", "config_toml",
           "default_spots", "preset_toml", "PRESETS", "MESH_KEYS", "naca0012_config_toml", "layers_toml_comment",
           "first_height_comment", "three_element_viscous_toml"]

#: The MeshSpec fields as a config writes them (the far field's half width in [farfield], the rest in [mesh]).
_FARFIELD_FIELDS = {"farfield_half_width": "half_width", "farfield_shape": "shape", "farfield_radius": "radius",
                    "farfield_center": "center"}
MESH_KEYS = {f.name: (f"farfield.{_FARFIELD_FIELDS[f.name]}" if f.name in _FARFIELD_FIELDS
                      else "boundary_layer" if f.name == "boundary_layer" else f"mesh.{f.name}")
             for f in dataclasses.fields(MeshSpec)}
_MAX_ORDER = 4  # as airfoilmesh.curving.MAX_ORDER (a config is read without loading the curving code)


@dataclass(frozen=True)
class Spot:
    """A local-refinement spot: elements whose centroid lies within ``r`` of (x, y) are refined."""

    name: str
    x: float
    y: float
    r: float


@dataclass(frozen=True)
class StudySpec:
    """The ``[study]`` table of ``airfoilmesh run`` (docs/reference.md [R10], [R11]).

    Attributes
    ----------
    spots : tuple of Spot or None
        Local-refinement spots; None: :func:`default_spots` of the geometry.
    omega, omega_compare : float, float or None
        Smoothing relaxation factor after local refinement (0.1), and a second one shown against it at the
        first spot (0.25; None skips it).
    uniform_levels : int
        Uniform refinements after the local one (3).
    windows : mapping of str to (x0, x1, y0, y1)
        Extra figure windows; the airfoil close-up window is computed when not given as ``airfoil``.
    order : int
        Geometric order q of the curved copies ``coarse_q{q}.gri``, ``local_q{q}.gri``; 1 writes none.
    adapt_cycles : int
        Cycles of the adaptation example (``adapt1.gri`` ...); 0 runs none.
    """

    spots: tuple[Spot, ...] | None = None
    omega: float = 0.1
    omega_compare: float | None = 0.25
    uniform_levels: int = 3
    windows: Mapping[str, tuple[float, float, float, float]] = field(default_factory=dict)
    order: int = 3
    adapt_cycles: int = 3


@dataclass(frozen=True)
class Config:
    """A loaded configuration: the placed elements, the mesh spec, the study, and the TOML text used.

    ``order`` is ``[mesh] order``: the geometric order q (1..4) that ``generate`` curves the walls to; ``flow`` the
    ``[flow]`` table (:func:`parse_flow`), the flow of the solver cases ``run --case`` writes.
    """

    elements: tuple[AirfoilElement, ...]
    spec: MeshSpec
    study: StudySpec
    source: str
    path: Path | None = None
    order: int = 1
    flow: Flow = field(default_factory=Flow)


# -------------------------------------------------------------------------------------------- loading
_ELEMENT_KEYS = ("name", "naca", "file", "circle", "chord", "leading_edge", "angle", "points", "closed_te",
                 "thickness", "tmr")


# The geometry functions' parameters (as their messages name them) -> the keys of an [[element]] table.
_ELEMENT_NAMES = {"chord": "chord", "angle": "angle", "leading_edge": "leading_edge", "NACA code": "naca",
                  "n": "points", "thickness": "thickness", "circle radius": "circle.radius",
                  "circle center": "circle.center"}


def _element(t: Mapping, i: int, base: Path) -> AirfoilElement:
    where = f"element[{i + 1}]."
    try:
        return _element_of(t, i, base, where)
    except GeometryError as exc:
        raise named_as(exc, {k: where + v for k, v in _ELEMENT_NAMES.items()}) from None


def _element_of(t: Mapping, i: int, base: Path, where: str) -> AirfoilElement:
    if not isinstance(t, Mapping):
        raise ConfigError(f"element[{i + 1}] = {quote(t)}; expected a table")
    check_keys(t, _ELEMENT_KEYS, where)
    name = get_value(t, "name", where, str, required=True)
    if not name or not name.isprintable() or any(c.isspace() for c in name):
        raise ConfigError(f"{where}name = {quote(name)}; expected one word of printable characters (it becomes a "
                          "boundary group name)")
    kinds = [k for k in ("naca", "file", "circle") if k in t]
    if len(kinds) != 1:
        raise ConfigError(f"element[{i + 1}] ({name}) needs exactly one of naca, file, circle; got "
                          f"{', '.join(kinds) or 'none'}")
    chord = get_value(t, "chord", where, NUMBER)
    le = number_pair(t, "leading_edge", where)
    angle = get_value(t, "angle", where, NUMBER)
    if kinds[0] == "circle":
        c = get_value(t, "circle", where, dict)
        check_keys(c, ("center", "radius"), f"{where}circle.")
        center = number_pair(c, "center", f"{where}circle.", (0.0, 0.0))
        radius = get_value(c, "radius", f"{where}circle.", NUMBER, required=True)
        return AirfoilElement.circle(name, center, float(radius))
    if kinds[0] == "naca" and "tmr" in t:
        return _tmr_element(t, name, where, chord, le, angle)
    if kinds[0] == "naca":
        code = get_value(t, "naca", where, str)
        n = get_value(t, "points", where, int, NACA_POINTS)
        closed = get_value(t, "closed_te", where, bool, True)
        thickness = get_value(t, "thickness", where, str, "vertical")
        return AirfoilElement.from_naca(name, code, chord=float(chord if chord is not None else 1.0),
                                        leading_edge=le or (0.0, 0.0), angle=float(angle or 0.0), n=n,
                                        closed_te=closed, thickness=thickness)
    for key in ("points", "closed_te", "thickness", "tmr"):
        if key in t:
            raise ConfigError(f"{where}{key} applies to naca elements only")
    path = Path(get_value(t, "file", where, str))
    if not path.is_absolute():
        path = base / path
    return AirfoilElement.from_file(name, path, chord=None if chord is None else float(chord),
                                    leading_edge=le, angle=None if angle is None else float(angle))


def _mesh_spec(doc: Mapping) -> MeshSpec:
    fields = {f.name: f for f in dataclasses.fields(MeshSpec)}
    kwargs: dict[str, Any] = {}
    far = doc.get("farfield", {})
    if not isinstance(far, Mapping):
        raise ConfigError(f"farfield = {quote(far)}; expected a table")
    kwargs.update(_farfield(far))
    mesh = doc.get("mesh", {})
    if not isinstance(mesh, Mapping):
        raise ConfigError(f"mesh = {quote(mesh)}; expected a table")
    known = [k for k in fields if k not in _NOT_MESH_KEYS] + ["order"]
    check_keys(mesh, known, "mesh.")
    for key, value in mesh.items():
        if key != "order":  # not Gmsh's business: generate curves the mesh Gmsh made
            kwargs[key] = value
    try:
        return MeshSpec(**kwargs)
    except ConfigError as exc:
        named = named_as(exc, MESH_KEYS)
        raise (named if named is not exc else ConfigError(f"[mesh]: {exc}")) from None
    except TypeError as exc:
        raise ConfigError(f"mesh: {exc}") from None


# ---------------------------------------------------------------------- far field, boundary layers
#: MeshSpec fields that are not ``[mesh]`` keys: ``[farfield]`` and ``[boundary_layer]`` give them.
_NOT_MESH_KEYS = ("farfield_half_width", "farfield_shape", "farfield_radius", "farfield_center", "boundary_layer")
_LAYER_KEYS = tuple(f.name for f in dataclasses.fields(LayerSpec))
#: The ways of giving the first height: an element's own way replaces these keys of the whole table.
_REPLACES = {"first_height": ("y_plus", "reynolds", "reference_length"), "y_plus": ("first_height",)}


def _farfield(far: Mapping) -> dict[str, Any]:
    """The MeshSpec fields of ``[farfield]``: ``half_width`` (the square), ``shape``, ``radius``, ``center``."""
    check_keys(far, ("half_width", "shape", "radius", "center"), "farfield.")
    out: dict[str, Any] = {}
    for key in ("half_width", "radius"):
        if key in far:
            out[f"farfield_{key}"] = float(get_value(far, key, "farfield.", NUMBER))
    if "shape" in far:
        out["farfield_shape"] = shape = get_value(far, "shape", "farfield.", str)
        if shape not in FARFIELD_SHAPES:
            raise ConfigError(f"farfield.shape = {quote(shape)}; expected \"square\" or \"circle\"")
    if "center" in far:
        out["farfield_center"] = number_pair(far, "center", "farfield.")
    for key in ("radius", "center"):
        if key in far and out.get("farfield_shape") != "circle":
            raise ConfigError(f"farfield.{key} applies to a circle; expected shape = \"circle\" with it")
    return out


def _tmr_element(t: Mapping, name: str, where: str, chord, le, angle) -> AirfoilElement:
    """``naca = "0012"`` with ``tmr = true``: the NASA TMR's sharp-trailing-edge NACA 0012, placed."""
    code = get_value(t, "naca", where, str)
    if get_value(t, "tmr", where, bool) is not True or code.strip().upper().removeprefix("NACA").strip() != "0012":
        raise ConfigError(f"{where}tmr = {quote(t['tmr'])} with naca = {quote(code)}; expected tmr = true with the "
                          "NACA 0012 (the TMR's section), or no tmr key")
    if "closed_te" in t or "thickness" in t:
        raise ConfigError(f"{where}closed_te and thickness do not apply to the TMR's NACA 0012 (tmr = true)")
    return AirfoilElement.from_tmr(name, chord=float(chord if chord is not None else 1.0),
                                   leading_edge=le or (0.0, 0.0), angle=float(angle or 0.0),
                                   n=get_value(t, "points", where, int, NACA_POINTS))


def _boundary_layer(t: Any, names: Sequence[str]) -> dict[str, LayerSpec]:
    """The ``[boundary_layer]`` table: element name -> LayerSpec.

    Its keys are :class:`~airfoilmesh.generate.LayerSpec` fields, for every element when they give a first
    height (``first_height`` or ``y_plus``); a ``[boundary_layer.NAME]`` table changes them for element NAME
    (a first height given there replaces the table's, whichever way each gives it)."""
    if not isinstance(t, Mapping):
        raise ConfigError(f"boundary_layer = {quote(t)}; expected a table")
    base = {k: v for k, v in t.items() if not isinstance(v, Mapping)}
    own = {k: v for k, v in t.items() if isinstance(v, Mapping)}
    check_keys(base, _LAYER_KEYS, "boundary_layer.")
    for name, sub in own.items():
        if name not in names:
            far = name in FARFIELD_GROUPS or name == CIRCLE_GROUP
            what = "layers asked for on a far-field group" if far else "no element of that name"
            raise ConfigError(f"boundary_layer.{key_name(name)}: {what}; expected one of the elements "
                              f"{', '.join(names)}")
        check_keys(sub, _LAYER_KEYS, f"boundary_layer.{key_name(name)}.")
    out = {}
    for name in [n for n in names if n in own or "first_height" in base or "y_plus" in base]:
        sub = own.get(name, {})
        kept = {k: v for k, v in base.items() if not any(k in _REPLACES[g] for g in _REPLACES if g in sub)}
        try:
            out[name] = LayerSpec(**{**kept, **sub})
        except ConfigError as exc:
            mine = name in own and str(exc).split(" ", 1)[0] in sub
            where = f"boundary_layer.{key_name(name)}." if mine else ("boundary_layer." if name not in own else
                                                                   f"boundary_layer.{key_name(name)}: ")
            raise ConfigError(f"{where}{exc}") from None
    if not out:
        raise ConfigError("boundary_layer: first_height or y_plus (with reynolds) is needed, in [boundary_layer] "
                          "for every element or in [boundary_layer.NAME] for element NAME")
    return out


def _with_layers(spec: MeshSpec, doc: Mapping, elements: Sequence[AirfoilElement]) -> MeshSpec:
    """``spec`` with the config's boundary layers; with layers and no ``[mesh] elements``, the sizes as given
    (the layers' cells are most of the mesh: no count is aimed at)."""
    if "boundary_layer" not in doc:
        return spec
    layers = _boundary_layer(doc["boundary_layer"], [e.name for e in elements])
    return spec.replace(boundary_layer=layers, **({} if "elements" in doc.get("mesh", {}) else {"elements": None}))


def _order(table: Mapping, where: str, default: int) -> int:
    q = get_value(table, "order", where, int, default)
    if not 1 <= q <= _MAX_ORDER:
        raise ConfigError(f"{where}order = {q}; expected the geometric order 1, 2, 3 or 4")
    return q


def _study(doc: Mapping) -> StudySpec:
    s = doc.get("study", {})
    if not isinstance(s, Mapping):
        raise ConfigError(f"study = {quote(s)}; expected a table")
    where = "study."
    check_keys(s, ("spots", "omega", "omega_compare", "uniform_levels", "windows", "order", "adapt_cycles"), where)
    spots = None
    if "spots" in s:
        raw = get_value(s, "spots", where, list)
        spots = []
        for i, sp in enumerate(raw):
            w = f"study.spots[{i + 1}]."
            if isinstance(sp, list):  # [x, y, r]
                if len(sp) != 3 or not all(isinstance(v, NUMBER) and not isinstance(v, bool) for v in sp):
                    raise ConfigError(f"study.spots[{i + 1}] = {quote(sp)}; expected [x, y, r] or a table")
                sp = {"x": sp[0], "y": sp[1], "r": sp[2]}
            if not isinstance(sp, Mapping):
                raise ConfigError(f"study.spots[{i + 1}] = {quote(sp)}; expected [x, y, r] or a table")
            check_keys(sp, ("name", "x", "y", "r"), w)
            r = float(get_value(sp, "r", w, NUMBER, required=True))
            if r <= 0:
                raise ConfigError(f"{w}r = {r}; expected a radius > 0")
            name = get_value(sp, "name", w, str, f"spot {i + 1}")
            x = float(get_value(sp, "x", w, NUMBER, required=True))
            spots.append(Spot(name, x, float(get_value(sp, "y", w, NUMBER, required=True)), r))
        spots = tuple(spots)
    omega = float(get_value(s, "omega", where, NUMBER, 0.1))
    if not 0 <= omega <= 1:
        raise ConfigError(f"study.omega = {omega}; expected a relaxation factor in [0, 1]")
    omega_compare = get_value(s, "omega_compare", where, (*NUMBER, bool), 0.25)
    if omega_compare is False:
        omega_compare = None
    elif omega_compare is True:
        raise ConfigError("study.omega_compare = true; expected a number in [0, 1] or false")
    elif not 0 <= omega_compare <= 1:
        raise ConfigError(f"study.omega_compare = {omega_compare}; expected a relaxation factor in [0, 1]")
    levels = get_value(s, "uniform_levels", where, int, 3)
    if not 0 <= levels <= 6:
        raise ConfigError(f"study.uniform_levels = {levels}; expected 0..6 (each level multiplies the count by 4)")
    windows = {}
    raw_windows = get_value(s, "windows", where, dict, {})
    for name, win in raw_windows.items():
        box = number_pair(raw_windows, name, "study.windows.", n=4)
        if not (box[0] < box[1] and box[2] < box[3]):
            raise ConfigError(f"study.windows.{key_name(name)} = {quote(win)}; expected [x0, x1, y0, y1] with x0 < x1, "
                              "y0 < y1")
        windows[name] = box
    cycles = get_value(s, "adapt_cycles", where, int, StudySpec.adapt_cycles)
    if not 0 <= cycles <= 8:
        raise ConfigError(f"study.adapt_cycles = {cycles}; expected 0..8 (cycles of the adaptation example, 0: none)")
    return StudySpec(spots, omega, None if omega_compare is None else float(omega_compare), levels, windows,
                     _order(s, where, StudySpec.order), cycles)


def parse_config(text: str, path: Path | None = None) -> Config | PassageConfig:
    """Parse config TOML text; ``path`` names the file in errors and is the base of relative paths.

    A config with a ``[passage]`` table is a blade passage's (a :class:`PassageConfig`); any other describes
    airfoil elements (a :class:`Config`)."""
    where = f"{path}: " if path else ""
    doc = parse_toml(text, path)
    try:
        if "passage" in doc:
            return parse_passage_config(doc, text, path)
        check_keys(doc, ("farfield", "mesh", "element", "boundary_layer", "study", "flow"), "")
        raw = doc.get("element")
        if raw is None:
            elements = tuple(three_element())
        else:
            if not isinstance(raw, list) or not raw:
                raise ConfigError("element must be one or more [[element]] tables")
            base = path.parent if path else Path.cwd()
            elements = tuple(_element(t, i, base) for i, t in enumerate(raw))
            names = [e.name for e in elements]
            dup = {n for n in names if names.count(n) > 1}
            if dup:
                raise ConfigError(f"element name {quote(sorted(dup)[0])} is used twice; names must be unique")
        spec = _with_layers(_mesh_spec(doc), doc, elements)
        order = _order(doc.get("mesh", {}), "mesh.", 1)
        study = _study(doc)
        flow = parse_flow(get_table(doc, "flow"))
    except InputError as exc:
        if path is None or str(path) in str(exc):
            raise
        raise type(exc)(f"{where}{exc}") from None
    return Config(elements, spec, study, text, path, order, flow)


def load_config(path: str | os.PathLike) -> Config | PassageConfig:
    r"""Load a config file: a :class:`Config`, or a :class:`PassageConfig` for one with a ``[passage]`` table.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> folder = tempfile.TemporaryDirectory()
    >>> path = pathlib.Path(folder.name, "foil.toml")
    >>> _ = path.write_text('[[element]]\nname = "Foil"\nnaca = "0012"\n[mesh]\nelements = 2000\n')
    >>> cfg = load_config(path)
    >>> [e.name for e in cfg.elements], cfg.spec.elements, cfg.study.uniform_levels
    (['Foil'], 2000, 3)
    >>> folder.cleanup()
    """
    path = Path(path)
    return parse_config(read_text(path), path)


# ------------------------------------------------------------------------------------------- preset
def config_toml(spec: MeshSpec | None = None) -> str:
    """The preset's config as TOML: a starting point for a user's own (``generate --print-config``)."""
    spec = spec or MeshSpec()
    lines = ["# airfoilmesh config: the seed's three-element airfoil (slat, main, flap).",
             "# Lengths are in chords of the main element.", "",
             "[farfield]", f"half_width = {spec.farfield_half_width!r}", "", "[mesh]"]
    for f in dataclasses.fields(MeshSpec):
        if f.name in _NOT_MESH_KEYS:
            continue
        value = getattr(spec, f.name)
        if value is None:
            lines.append(f"# {f.name} = (automatic)")
        else:
            lines.append(f"{f.name} = {toml_value(value)}")
    lines.append("order = 1                # geometric order of the wall elements, 1..4 (generate curves them)")
    lines += [""] + layers_toml_comment()
    for name, code, chord, le, angle in THREE_ELEMENT:
        lines += ["", "[[element]]", f'name = "{name}"', f'naca = "{code}"', f"chord = {chord!r}",
                  f"leading_edge = [{le[0]!r}, {le[1]!r}]",
                  f"angle = {angle!r}              # degrees, positive = trailing edge down"]
    s = StudySpec()
    lines += ["", "[study]", f"omega = {s.omega!r}", f"omega_compare = {s.omega_compare!r}",
              f"uniform_levels = {s.uniform_levels}",
              f"order = {s.order}".ljust(27) + f"# curved copies coarse_q{s.order}.gri, local_q{s.order}.gri (1: none)",
              f"adapt_cycles = {s.adapt_cycles}".ljust(27)
              + "# the adaptation example: adapt1.gri, adapt2.gri, ... (0: none)",
              "# spots = [[x, y, r], ...]     (default: leading edge, gaps between elements, trailing edge)"]
    return "\n".join(lines) + "\n"


def layers_toml_comment(reynolds: float = 9e6) -> list[str]:
    """Comment lines: a ``[boundary_layer]`` table to start from, and the first heights of y+ = 1 by Reynolds
    number (Schlichting's flat plate, :func:`~airfoilmesh.geometry.first_height`)."""
    re = f"{reynolds:.3g}".replace("e+0", "e")
    return ["# [boundary_layer]          # quad layers on every element's wall (docs/guide/generate.md); a",
            "#                           # [boundary_layer.NAME] table changes these keys for element NAME",
            "# y_plus = 1.0              # the first cell's y+ at reynolds (or: first_height = ... in chords)",
            f"# reynolds = {re}".ljust(28) + "# of reference_length (default: the largest element's chord)",
            "# growth = 1.15             # ratio of consecutive layer heights",
            "# layers = 40               # default: the stacks grow until the layer height reaches the spacing",
            "#"] + first_height_comment()


def first_height_comment(reynolds: Sequence[float] | None = None) -> list[str]:
    """Comment lines: the formula and the table of first heights of y+ = 1 at ``reynolds`` (default
    :data:`~airfoilmesh.geometry.wall_units.TABLE_REYNOLDS`), from :func:`~airfoilmesh.geometry.first_height`."""
    from ..geometry.wall_units import TABLE_REYNOLDS, first_height_table

    rows = first_height_table(TABLE_REYNOLDS if reynolds is None else reynolds)
    return ["# First-cell height for y+ = 1, in reference lengths: Cf = (2 log10 Re - 0.65)^-2.3,",
            "# u_tau = U sqrt(Cf / 2), y = y+ nu / u_tau = y+ L / (Re sqrt(Cf / 2)).",
            "#   Re          Cf         first height"] + [
            f"#   {f'{r:.3g}'.replace('e+0', 'e'):<11} {cf:<10.5f} {h:.3e}" for r, cf, h in rows]


def naca0012_config_toml() -> str:
    """The viscous NACA 0012 preset's config as TOML: the NASA TMR's section at Re = 6e6, y+ = 1 layers, a
    circular far field 500 chords out (docs/design/layers.md)."""
    from ..geometry.wall_units import CHORD_REYNOLDS, first_height

    return "\n".join([
        "# airfoilmesh config: the viscous NACA 0012 of the NASA Turbulence Modeling Resource (TMR): its",
        "# sharp-trailing-edge section, chord 1, boundary layers of y+ = 1 at Re = 6 million, a circular",
        "# far field 500 chords out. Lengths are in chords.", "#", *first_height_comment(CHORD_REYNOLDS), "",
        "[farfield]", 'shape = "circle"', "radius = 500.0", "",
        "[mesh]                     # no elements: the sizes as given (most of the cells are the layers')",
        "wall_size = 0.02", "wall_angle = 10.0", "box_size = 0.065", "farfield_size = 50.0", "",
        "[boundary_layer]", "y_plus = 1.0".ljust(27) + f"# a first height of {first_height(1.0, 6e6):.4g} chords",
        "reynolds = 6e6", "growth = 1.15", "",
        "[[element]]", 'name = "Airfoil"', 'naca = "0012"',
        "tmr = true                 # the TMR's scaled formula, its trailing edge sharp", "",
        "[study]                    # run --preset naca0012: the coarse mesh and its uniform levels",
        "uniform_levels = 3         # level 3: about 1.15 million elements (a 53 MB .gri)"]) + "\n"


def preset_config(name: str = "three-element") -> Config | PassageConfig:
    """A built-in config: the three-element airfoil with the default mesh and study (the default, docs/reference.md
    [R13]), ``"passage"``, the blade passage of [R15] (:func:`passage_config_toml`), ``"naca0012"``, the TMR's
    viscous NACA 0012 (:func:`naca0012_config_toml`), or ``"three-element-viscous"``
    (:func:`three_element_viscous_toml`)."""
    return parse_config(preset_toml(name))


def default_spots(elements: Sequence[AirfoilElement]) -> tuple[Spot, ...]:
    """The refinement spots of docs/reference.md [R10] for any geometry.

    The first element's leading edge (r = 0.04 c), the gap between each pair of consecutive elements (r = 0.06 c,
    midway between one trailing edge and the next leading edge) and the last element's trailing edge
    (r = 0.04 c); c is the largest element's extent in x. A circle's upstream (-x) and downstream (+x) points,
    ``front`` and ``back``, stand in for its edges (the flow runs along +x).
    """
    if not elements:
        return ()
    c = max(float(np.ptp(e.points[:, 0])) for e in elements)
    ends = [_ends(e) for e in elements]
    (le_name, le), _ = ends[0]
    spots = [Spot(f"{elements[0].name} {le_name}", float(le[0]), float(le[1]), 0.04 * c)]
    for a, b, (_, (_, te)), ((_, le), _) in zip(elements, elements[1:], ends, ends[1:]):
        mid = 0.5 * (te + le)
        spots.append(Spot(f"{a.name}-{b.name} gap", float(mid[0]), float(mid[1]), 0.06 * c))
    _, (te_name, te) = ends[-1]
    spots.append(Spot(f"{elements[-1].name} {te_name}", float(te[0]), float(te[1]), 0.04 * c))
    return tuple(spots)


def _ends(element: AirfoilElement) -> tuple[tuple[str, np.ndarray], tuple[str, np.ndarray]]:
    """((name, point) of the leading edge, (name, point) of the trailing edge); for a circle, its upstream
    and downstream points, named ``front`` and ``back``."""
    if isinstance(element.curve, CircleCurve):
        centre, r = element.curve.center, element.curve.radius
        return ("front", centre - (r, 0.0)), ("back", centre + (r, 0.0))
    return ("leading edge", element.leading_edge), ("trailing edge", element.trailing_edge)


def three_element_viscous_toml() -> str:
    """The three-element airfoil with boundary layers of y+ = 1 at Re = 9e6 as TOML (the preset
    ``three-element-viscous``, ``examples/three-element-viscous.toml``)."""
    from ..geometry.wall_units import first_height

    return "\n".join([
        "# airfoilmesh config: the built-in three-element airfoil (slat, main element, flap) with boundary",
        "# layers of y+ = 1 at Re = 9 million on every element, a circular far field 500 chords out. Lengths",
        "# are in chords of the main element. No [[element]] tables: the preset's three elements.",
        "#   airfoilmesh generate --config three-element-viscous.toml -o viscous.gri",
        "#   airfoilmesh run three-element-viscous.toml -o viscous-study      (the viscous study)", "",
        "[farfield]", 'shape = "circle"', "radius = 500.0", "",
        "[mesh]                     # no elements: the sizes as given (most of the cells are the layers')",
        "wall_size = 0.02", "wall_angle = 10.0", "",
        "[boundary_layer]",
        "y_plus = 1.0".ljust(27) + f"# the first cell's y+ (a first height of {first_height(1.0, 9e6):.4g} chords)",
        "reynolds = 9e6             # of reference_length: by default the largest element's chord",
        "growth = 1.15", "",
        "[boundary_layer.Slat]      # the slat's own keys: a gentler growth in its cove",
        "growth = 1.12", "",
        "[study]                    # run: the coarse layer mesh and its uniform levels",
        "uniform_levels = 2         # 3 makes about 1.9 million elements"]) + "\n"


PRESETS = ("three-element", "passage", "naca0012", "three-element-viscous")
"""The built-in configs: the three-element airfoil (the default, docs/reference.md [R13]), the blade passage
([R15]), the viscous NACA 0012 of the NASA TMR (docs/design/layers.md) and the three-element airfoil with layers
at Re = 9e6."""


def preset_toml(name: str = "three-element") -> str:
    """The TOML of a named preset (:data:`PRESETS`)."""
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {quote(name)}; expected one of {', '.join(PRESETS)}")
    if name == "naca0012":
        return naca0012_config_toml()
    if name == "three-element-viscous":
        return three_element_viscous_toml()
    return passage_config_toml() if name == "passage" else config_toml()


