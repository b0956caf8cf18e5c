"""Winds aloft from files (issue 30; docs/release.md, "Winds aloft"): a University of
Wyoming TEXT:LIST sounding, a plain CSV table, or a GRIB2 forecast on pressure levels,
each turned into a :class:`~foilpath.environment.wind.LayeredProfile` with heights above
the target's ground.

Formats
-------
``wyoming``
    The sounding page's text (``<PRE>`` block or the plain text): a dashed rule, the
    header ``PRES HGHT TEMP DWPT ... DRCT SKNT ...``, a units line, a dashed rule, then
    one fixed-width row per level (7 characters a column, right-aligned; lower levels
    may leave columns blank).  Heights are geopotential metres above MSL, ``DRCT`` the
    direction the wind blows from (deg), ``SKNT`` its speed (knots).  Levels without a
    wind are skipped; the table ends at the first line that is not a row (the station
    information).
``csv``
    A line ``# heights: msl`` or ``# heights: target`` (above the target's ground) first,
    then a header naming ``height_m``, ``speed_mps`` and ``from_deg`` (any order, other
    columns ignored), then one row per level; ``#`` lines are comments.
``grib2``
    GFS/ECMWF-style fields on isobaric levels: ``u``, ``v`` (m/s) and ``gh``
    (geopotential height, gpm ≈ m above MSL) or ``z`` (geopotential, m²/s², divided by
    g₀), read with cfgrib (``filter_by_keys={"typeOfLevel": "isobaricInhPa"}``,
    ecmwf/cfgrib#263) at the grid point nearest the target's latitude/longitude and the
    forecast time nearest ``time`` (the only one if the file has one).

Heights above MSL are made relative with the target's ground elevation (the DEM's datum,
EGM96 for SRTM: the geoid, MSL to within the accuracy of a sounding).  Every problem is a
:class:`WindFileError` naming the file and the line or field.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..environment.wind import LayeredProfile
from ..units import KT

__all__ = ["FORMATS", "WindFileError", "read_winds_aloft", "target_lat_lon"]

FORMATS = ("wyoming", "csv", "grib2")
MAX_TEXT_BYTES = 5_000_000
"""Largest sounding or CSV file read, bytes."""
G0 = 9.80665


class WindFileError(ValueError):
    """A winds-aloft file could not be read; the message names the file and the line or
    field."""


def _text(path: Path) -> list[str]:
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise WindFileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if size > MAX_TEXT_BYTES:
        raise WindFileError(f"{path}: {size:,} bytes is over the {MAX_TEXT_BYTES:,}-byte "
                            "limit of a winds-aloft text file")
    try:
        return path.read_text(encoding="utf-8-sig").splitlines()
    except UnicodeDecodeError as exc:
        raise WindFileError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise WindFileError(f"{path}: cannot read: {exc.strerror or exc}") from None


def _wyoming(path: Path) -> tuple[list, str]:
    """(rows (height_msl_m, speed_mps, from_deg), "msl") of a TEXT:LIST sounding."""
    lines = _text(path)
    head_i = next((i for i, ln in enumerate(lines)
                   if "PRES" in ln.split() and "HGHT" in ln.split()), None)
    if head_i is None:
        raise WindFileError(f"{path}: no header line with PRES and HGHT (not a University "
                            "of Wyoming TEXT:LIST sounding)")
    head = lines[head_i]
    names = head.split()
    for need in ("HGHT", "DRCT", "SKNT"):
        if need not in names:
            raise WindFileError(f"{path}: line {head_i + 1}: no {need} column in the header")
    # fixed-width columns: each ends where its name ends
    ends, pos = [], 0
    for nm in names:
        pos = head.index(nm, pos) + len(nm)
        ends.append(pos)
    starts = [0] + ends[:-1]
    col = {nm: (s, e) for nm, s, e in zip(names, starts, ends)}
    i = head_i + 1
    # the units line and the dashed rule
    while i < len(lines) and (not lines[i].strip() or set(lines[i].strip()) == {"-"}
                              or lines[i].split()[0] in ("hPa", "mb")):
        i += 1
    rows = []
    for j in range(i, len(lines)):
        ln = lines[j]
        if not ln.strip() or set(ln.strip()) == {"-"}:
            if rows:
                break
            continue
        if not ln.lstrip()[0].isdigit() and not ln.lstrip()[0] == ".":
            break  # the station information after the table

        def field(nm, j=j, ln=ln):
            s, e = col[nm]
            txt = ln[s:e].strip() if len(ln) >= s else ""
            if not txt:
                return math.nan
            try:
                return float(txt)
            except ValueError:
                raise WindFileError(f"{path}: line {j + 1}: {nm} {txt!r} is not a number") \
                    from None

        h, d, sk = field("HGHT"), field("DRCT"), field("SKNT")
        if math.isnan(h) or math.isnan(d) or math.isnan(sk):
            continue  # a level without a height or a wind
        if not (0.0 <= d <= 360.0) or sk < 0.0:
            raise WindFileError(f"{path}: line {j + 1}: wind {d:g} deg {sk:g} kt out of range")
        rows.append((h, sk * KT, d % 360.0, j + 1))
    if not rows:
        raise WindFileError(f"{path}: no level with HGHT, DRCT and SKNT in the table")
    return rows, "msl"


def _csv(path: Path) -> tuple[list, str]:
    """(rows, datum) of a CSV table (module docstring)."""
    lines = _text(path)
    datum = None
    header = None
    rows = []
    for j, raw in enumerate(lines, 1):
        ln = raw.strip()
        if not ln:
            continue
        if ln.startswith("#"):
            body = ln[1:].strip().lower()
            if body.startswith("heights"):
                val = body.split(":", 1)[1].strip() if ":" in body else ""
                if val in ("msl", "amsl"):
                    datum = "msl"
                elif val in ("target", "above target ground", "target ground", "agl-target"):
                    datum = "target"
                else:
                    raise WindFileError(f"{path}: line {j}: heights must be 'msl' or "
                                        f"'target' (above the target's ground), got {val!r}")
            continue
        cells = [c.strip() for c in ln.split(",")]
        if header is None:
            if datum is None:
                raise WindFileError(f"{path}: line {j}: a '# heights: msl' or "
                                    "'# heights: target' line must come before the table")
            header = cells
            for need in ("height_m", "speed_mps", "from_deg"):
                if need not in header:
                    raise WindFileError(f"{path}: line {j}: no {need} column in the header "
                                        f"({', '.join(header)})")
            continue
        if len(cells) != len(header):
            raise WindFileError(f"{path}: line {j}: {len(cells)} fields, the header has "
                                f"{len(header)}")
        vals = {}
        for nm in ("height_m", "speed_mps", "from_deg"):
            txt = cells[header.index(nm)]
            try:
                v = float(txt)
            except ValueError:
                raise WindFileError(f"{path}: line {j}: {nm} {txt!r} is not a number") \
                    from None
            if not math.isfinite(v):
                raise WindFileError(f"{path}: line {j}: {nm} is not finite")
            vals[nm] = v
        if vals["speed_mps"] < 0.0 or vals["speed_mps"] > 150.0:
            raise WindFileError(f"{path}: line {j}: speed_mps {vals['speed_mps']:g} out of "
                                "[0, 150]")
        if not (0.0 <= vals["from_deg"] <= 360.0):
            raise WindFileError(f"{path}: line {j}: from_deg {vals['from_deg']:g} out of "
                                "[0, 360]")
        rows.append((vals["height_m"], vals["speed_mps"], vals["from_deg"] % 360.0, j))
    if datum is None:
        raise WindFileError(f"{path}: no '# heights: msl' or '# heights: target' line")
    if not rows:
        raise WindFileError(f"{path}: no rows")
    return rows, datum


def target_lat_lon(georef: dict | None, target_ne) -> tuple[float, float] | None:
    """Latitude and longitude (deg) of the target from a terrain's georeference (its
    reference point and the target's local offset; spherical, good to metres over a
    crop), or None without one."""
    if not georef or "ref_lat_deg" not in georef:
        return None
    lat0, lon0 = float(georef["ref_lat_deg"]), float(georef["ref_lon_deg"])
    r = 6_371_008.8
    lat = lat0 + math.degrees(float(target_ne[0]) / r)
    lon = lon0 + math.degrees(float(target_ne[1]) / (r * math.cos(math.radians(lat0))))
    return lat, lon


def _grib2(path: Path, lat_lon, time: str | None) -> tuple[list, str]:
    """(rows, "msl") of a GRIB2 file on pressure levels at ``lat_lon`` and ``time``."""
    try:
        import cfgrib  # noqa: F401
        import xarray as xr
    except ImportError as exc:
        raise WindFileError(f"{path}: reading GRIB2 needs cfgrib, xarray and eccodes "
                            f"(pip install foilpath[grib]): {exc}") from None
    if lat_lon is None:
        raise WindFileError(f"{path}: a GRIB2 profile needs the target's latitude and "
                            "longitude: give a georeferenced terrain (a DEM file or a "
                            "built-in other than 'flat')")
    if not path.is_file():
        raise WindFileError(f"{path}: no such file")
    try:
        ds = xr.open_dataset(path, engine="cfgrib", backend_kwargs={
            "filter_by_keys": {"typeOfLevel": "isobaricInhPa"}, "indexpath": ""})
    except Exception as exc:  # cfgrib raises many kinds
        raise WindFileError(f"{path}: not a readable GRIB2 file on pressure levels: "
                            f"{exc}") from None
    with ds:
        for need in ("u", "v"):
            if need not in ds:
                raise WindFileError(f"{path}: field {need!r} missing (variables: "
                                    f"{', '.join(ds.data_vars) or 'none'})")
        if "gh" in ds:
            hgt = ds["gh"]
        elif "z" in ds:
            hgt = ds["z"] / G0
        else:
            raise WindFileError(f"{path}: field 'gh' (geopotential height) or 'z' "
                                "(geopotential) missing")
        sel = {}
        lat, lon = lat_lon
        if "latitude" in ds.dims or "latitude" in ds.coords:
            sel["latitude"] = lat
            lons = np.asarray(ds["longitude"])
            sel["longitude"] = lon % 360.0 if lons.min() >= 0.0 else lon
        u, v, z = (x.sel(sel, method="nearest") if sel else x for x in (ds["u"], ds["v"], hgt))
        for dim in ("valid_time", "time", "step"):
            if dim in u.dims:
                if u.sizes[dim] > 1 and time is None:
                    raise WindFileError(f"{path}: {u.sizes[dim]} times in the file: give "
                                        "wind.profile.time")
                if time is not None and dim in ("valid_time", "time"):
                    t = np.datetime64(time.replace("Z", ""))
                    u, v, z = (x.sel({dim: t}, method="nearest") for x in (u, v, z))
                else:
                    u, v, z = (x.isel({dim: 0}) for x in (u, v, z))
        lev = "isobaricInhPa"
        if lev not in u.dims:
            u, v, z = (x.expand_dims(lev) for x in (u, v, z))
        uu, vv, zz = (np.asarray(x.transpose(lev, ...), dtype=float).reshape(-1)
                      for x in (u, v, z))
    rows = []
    for k in range(uu.size):
        if not (math.isfinite(uu[k]) and math.isfinite(vv[k]) and math.isfinite(zz[k])):
            continue
        speed = math.hypot(uu[k], vv[k])
        # u east, v north (the air moves to): from = direction opposite
        frm = (math.degrees(math.atan2(-uu[k], -vv[k]))) % 360.0
        rows.append((float(zz[k]), speed, frm, k + 1))
    if not rows:
        raise WindFileError(f"{path}: no finite level of u, v and gh")
    return rows, "msl"


def read_winds_aloft(path: str | Path, fmt: str, ground_elevation_m: float = 0.0,
                     lat_lon: tuple | None = None, time: str | None = None,
                     datum: str | None = None) -> LayeredProfile:
    """A winds-aloft file as a LayeredProfile, heights above the target's ground.

    Parameters
    ----------
    path : path
    fmt : {"wyoming", "csv", "grib2"}
    ground_elevation_m : float
        The target's ground above MSL (the DEM's datum), m: subtracted from MSL heights.
    lat_lon : (float, float), optional
        The target's latitude and longitude, deg (GRIB2: the grid point nearest it).
    time : str, optional
        ISO 8601 time (GRIB2: the forecast time nearest it).
    datum : {"msl", "target"}, optional
        Overrides a CSV's heights line (not used for the other formats).

    Raises
    ------
    WindFileError
        Naming the file and the line or field.
    """
    p = Path(path)
    if fmt not in FORMATS:
        raise WindFileError(f"{p}: format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    if fmt == "wyoming":
        rows, dat = _wyoming(p)
    elif fmt == "csv":
        rows, dat = _csv(p)
    else:
        rows, dat = _grib2(p, lat_lon, time)
    if datum is not None and fmt == "csv":
        dat = datum
    if fmt == "grib2":
        rows.sort(key=lambda r: r[0])  # pressure levels: any order in the file
    off = float(ground_elevation_m) if dat == "msl" else 0.0
    alts, spd, frm = [], [], []
    for h, s, d, where in rows:
        if alts and h - off <= alts[-1]:
            if h - off == alts[-1]:
                continue  # a repeated level (soundings repeat the surface)
            raise WindFileError(f"{p}: line {where}: heights must increase")
        alts.append(h - off)
        spd.append(s)
        frm.append(d)
    if len(alts) < 2:
        raise WindFileError(f"{p}: at least two levels with a wind are needed, found "
                            f"{len(alts)}")
    return LayeredProfile.from_meteorological(alts, spd, frm)
