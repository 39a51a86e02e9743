"""An XDMF file beside a result, so that ParaView and VisIt open its frames directly.

XDMF (https://www.xdmf.org) is a small XML file that describes arrays kept in an HDF5 file: it
copies no data. :func:`write_xdmf` describes the frames of a result file (the discs, the SPH
particles and the elements, each a grid over time) by reference to the result's own datasets,
so the XDMF file is small (about 3 kB per frame) whatever the number of particles, and stays
valid as long as it sits at the same place relative to the result.

Layout: the ``Domain`` holds one temporal collection per kind of particle present: ``discs``
and ``sph`` (``Polyvertex`` grids, one point per particle, fields ``velocity`` and the static
``radius``, ``mass``, ``body``, ``role`` of the discs or ``pressure``, ``density`` and ``mass``
of the SPH particles), and ``elements`` (``Quadrilateral`` grid, the corners per frame, cell
field ``element``: the index into ``particles/elements/names``, listed in the grid's
``Information``). Each frame of a grid is a ``HyperSlab`` of the time-dependent dataset's
``value`` at that row, its time the dataset's ``time``. Values are SI, as in the result file
(docs/results-format.md), listed in the ``Domain``'s ``Information`` named ``units``; discs
removed from the analysis have NaN coordinates.

Reads the HDF5 file with h5py and imports nothing above the results layer.
"""

from __future__ import annotations

import os
import pathlib
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from typing import Any

import h5py
import numpy as np

from tsunami2d.results.format import PARTIAL_SUFFIX, partial_path

__all__ = ["XDMF_SUFFIX", "write_xdmf", "xdmf_path"]

XDMF_SUFFIX = ".xdmf"

#: Static per-particle datasets shown as fields, per particle group, when present.
_STATIC_FIELDS = {"discs": ("radius", "mass", "body", "role"), "sph": ("mass",)}
#: Time-dependent per-particle datasets shown as fields, per particle group, when present.
_SERIES_FIELDS = {"discs": ("velocity",), "sph": ("velocity", "pressure", "density")}


def xdmf_path(result_path: str | os.PathLike[str]) -> pathlib.Path:
    """Where :func:`write_xdmf` puts the XDMF file of ``result_path`` by default: beside it,
    ``run.h5`` (or ``run.h5.partial``) -> ``run.xdmf``."""
    p = pathlib.Path(result_path)
    if p.name.endswith(PARTIAL_SUFFIX):
        p = p.with_name(p.name[: -len(PARTIAL_SUFFIX)])
    return p.with_suffix(XDMF_SUFFIX)


def _number_type(dtype: np.dtype[Any]) -> tuple[str, str]:
    """XDMF ``NumberType`` and ``Precision`` of a numpy dtype."""
    kind, size = dtype.kind, dtype.itemsize
    if kind == "f":
        return "Float", str(size)
    if kind == "i":
        return ("Char", "1") if size == 1 else ("Int", str(size))
    if kind in "ub":
        return ("UChar", "1") if size == 1 else ("UInt", str(size))
    raise ValueError(f"no XDMF number type for {dtype}")


def _dims(shape: tuple[int, ...]) -> str:
    return " ".join(str(int(n)) for n in shape)


def _hdf_item(parent: ET.Element, href: str, ds: h5py.Dataset) -> ET.Element:
    number, precision = _number_type(ds.dtype)
    item = ET.SubElement(parent, "DataItem", Dimensions=_dims(ds.shape), NumberType=number,
                         Precision=precision, Format="HDF")  # fmt: skip
    item.text = f"{href}:{ds.name}"
    return item


def _xml_item(parent: ET.Element, values: np.ndarray, number: str = "Int") -> ET.Element:
    item = ET.SubElement(parent, "DataItem", Dimensions=_dims(values.shape), NumberType=number,
                         Precision="4", Format="XML")  # fmt: skip
    item.text = " ".join(str(v) for v in values.reshape(-1).tolist())
    return item


def _slab(parent: ET.Element, href: str, ds: h5py.Dataset, row: int) -> ET.Element:
    """Row ``row`` of ``ds`` (n_frames, ...) as a HyperSlab of shape ``ds.shape[1:]``."""
    rest = tuple(int(n) for n in ds.shape[1:])
    slab = ET.SubElement(parent, "DataItem", ItemType="HyperSlab", Type="HyperSlab",
                         Dimensions=_dims(rest))  # fmt: skip
    rank = len(ds.shape)
    selection = np.array(
        [[row] + [0] * (rank - 1), [1] * rank, [1, *rest]], dtype=np.int64
    )  # start, stride, count
    _xml_item(slab, selection)
    _hdf_item(slab, href, ds)
    return slab


def _series(group: h5py.Group, name: str) -> tuple[h5py.Dataset, np.ndarray] | None:
    """(value dataset, time array) of a time-dependent group, or None."""
    g = group.get(name)
    if not isinstance(g, h5py.Group) or "value" not in g or "time" not in g:
        return None
    value, time = g["value"], np.asarray(g["time"][()], dtype=np.float64)
    if not isinstance(value, h5py.Dataset):
        return None
    return value, time


def _attribute(grid: ET.Element, name: str, ds: h5py.Dataset, per_frame: bool) -> ET.Element:
    """A point field of ``grid``: scalar per particle, or a vector (x, y)."""
    rank = ds.ndim - (1 if per_frame else 0)
    kind = "Scalar" if rank == 1 else "Vector"
    return ET.SubElement(grid, "Attribute", Name=name, AttributeType=kind, Center="Node")


def _unit(ds: h5py.Dataset) -> str:
    unit = ds.attrs.get("unit", "")
    return unit.decode() if isinstance(unit, bytes) else str(unit)


def _particle_grids(root: h5py.Group, group_name: str, href: str,
                    units: dict[str, str]) -> ET.Element | None:  # fmt: skip
    group = root.get(f"particles/{group_name}")
    if not isinstance(group, h5py.Group):
        return None
    pos = _series(group, "position")
    if pos is None or pos[0].ndim != 3 or pos[0].shape[1] == 0:
        return None
    position, time = pos
    n = int(position.shape[1])
    series = {}
    for name in _SERIES_FIELDS[group_name]:
        s = _series(group, name)
        if s is not None and s[0].ndim >= 2 and s[0].shape[1] == n:
            series[name] = s[0]
    static = {}
    for name in _STATIC_FIELDS[group_name]:
        ds = group.get(name)
        if isinstance(ds, h5py.Dataset) and ds.shape == (n,):
            static[name] = ds
    n_frames = min([len(time), position.shape[0], *(ds.shape[0] for ds in series.values())])
    collection = ET.Element("Grid", Name=group_name, GridType="Collection",
                            CollectionType="Temporal")  # fmt: skip
    for k in range(n_frames):
        grid = ET.SubElement(collection, "Grid", Name=f"{group_name} {k}", GridType="Uniform")
        ET.SubElement(grid, "Time", Value=repr(float(time[k])))
        ET.SubElement(grid, "Topology", TopologyType="Polyvertex", NumberOfElements=str(n),
                      NodesPerElement="1")  # fmt: skip
        geometry = ET.SubElement(grid, "Geometry", GeometryType="XY")
        _slab(geometry, href, position, k)
        for name, ds in series.items():
            _slab(_attribute(grid, name, ds, per_frame=True), href, ds, k)
        for name, ds in static.items():
            _hdf_item(_attribute(grid, name, ds, per_frame=False), href, ds)
    units[f"{group_name} position"] = _unit(position)
    for name, ds in {**series, **static}.items():
        units[f"{group_name} {name}"] = _unit(ds)
    return collection


def _element_grids(root: h5py.Group, href: str, units: dict[str, str]) -> ET.Element | None:
    group = root.get("particles/elements")
    if not isinstance(group, h5py.Group):
        return None
    got = _series(group, "corners")
    if got is None or got[0].ndim != 4 or got[0].shape[1] == 0:
        return None
    corners, time = got
    n_el = int(corners.shape[1])
    names_ds = group.get("names")
    names = (
        [str(v) for v in names_ds.asstr()[()]]
        if isinstance(names_ds, h5py.Dataset) and names_ds.shape == (n_el,)
        else [f"element {i}" for i in range(n_el)]
    )
    connectivity = np.arange(4 * n_el, dtype=np.int64).reshape(n_el, 4)
    index = np.arange(n_el, dtype=np.int64)
    collection = ET.Element("Grid", Name="elements", GridType="Collection",
                            CollectionType="Temporal")  # fmt: skip
    ET.SubElement(collection, "Information", Name="element_names", Value=", ".join(names))
    for k in range(min(len(time), corners.shape[0])):
        grid = ET.SubElement(collection, "Grid", Name=f"elements {k}", GridType="Uniform")
        ET.SubElement(grid, "Time", Value=repr(float(time[k])))
        topology = ET.SubElement(grid, "Topology", TopologyType="Quadrilateral",
                                 NumberOfElements=str(n_el))  # fmt: skip
        # The connectivity as a whole-array HyperSlab of itself: VTK's XDMF reader (ParaView's)
        # would otherwise cache the first frame's points for every frame of a grid whose
        # topology is a plain DataItem, and log an error about it.
        whole = ET.SubElement(topology, "DataItem", ItemType="HyperSlab", Type="HyperSlab",
                              Dimensions=_dims(connectivity.shape))  # fmt: skip
        _xml_item(whole, np.array([[0, 0], [1, 1], [n_el, 4]], dtype=np.int64))
        _xml_item(whole, connectivity)
        geometry = ET.SubElement(grid, "Geometry", GeometryType="XY")
        slab = _slab(geometry, href, corners, k)
        slab.set("Dimensions", _dims((4 * n_el, 2)))  # the corners as one list of points
        attr = ET.SubElement(grid, "Attribute", Name="element", AttributeType="Scalar",
                             Center="Cell")  # fmt: skip
        _xml_item(attr, index)
    units["elements corners"] = _unit(corners)
    return collection


def _grids(f: h5py.File, href: str, units: dict[str, str]) -> Iterator[ET.Element]:
    for grid in (
        _particle_grids(f, "discs", href, units),
        _particle_grids(f, "sph", href, units),
        _element_grids(f, href, units),
    ):
        if grid is not None:
            yield grid


def write_xdmf(
    result_path: str | os.PathLike[str], out: str | os.PathLike[str] | None = None
) -> pathlib.Path:
    """Write the XDMF file of the result at ``result_path`` (default :func:`xdmf_path`, beside
    it) and return its path. A ``.partial`` file of a run in progress is described as far as
    it goes (write it again later for the rest).

    Raises ``FileNotFoundError`` if there is no such file and ``ValueError`` if it is not a
    Tsunami2D result or recorded no frames (``outputs.frames``) to describe.
    """
    p = pathlib.Path(result_path)
    if not p.exists() and partial_path(p).exists():
        p = partial_path(p)
    if not p.exists():
        raise FileNotFoundError(f"no Tsunami2D result at {p}")
    target = pathlib.Path(out) if out is not None else xdmf_path(p)
    href = os.path.relpath(p.resolve(), target.resolve().parent).replace(os.sep, "/")
    if ":" in href:
        raise ValueError(f"the result's path {href!r} has a ':', which XDMF cannot refer to")
    if not h5py.is_hdf5(p):
        raise ValueError(f"{p} is not a Tsunami2D result (not an HDF5 file)")
    with h5py.File(p, "r", locking=False) as f:
        creator = f.get("h5md/creator")
        name = creator.attrs.get("name", "") if isinstance(creator, h5py.Group) else ""
        if (name.decode() if isinstance(name, bytes) else str(name)) != "tsunami2d":
            raise ValueError(f"{p} is an HDF5 file but not a Tsunami2D result")
        units: dict[str, str] = {}
        grids = list(_grids(f, href, units))
    if not grids:
        raise ValueError(
            f"{p} has no frames to describe: record them with outputs.frames in the scene"
        )
    root = ET.Element("Xdmf", Version="3.0")
    domain = ET.SubElement(root, "Domain")
    listed = "; ".join(f"{k} {u}" for k, u in units.items() if u and u != "1")
    ET.SubElement(domain, "Information", Name="units", Value=f"SI, time in s; {listed}")
    domain.extend(grids)
    ET.indent(root)
    text = '<?xml version="1.0" ?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(target.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, target)
    return target
