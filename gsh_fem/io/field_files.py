"""Field files of a scene, for ParaView: XDMF (+h5) with one grid per time step, and VTX.

- ``name.xdmf``: the mesh and every field in one grid per time step (ParaView's XDMF reader
  then colours by any field and warps by the displacement without Merge Blocks). XDMF holds
  P1 (nodal) and cell (DG0) values: other fields are interpolated to them (a P2 displacement
  to its vertex values, a DG1 stress to its cell midpoints).
- ``name.bp`` (VTX, ADIOS2; ParaView's ADIOS2VTXReader): the fields at their own degree; when
  they differ (a P2 displacement next to a DG1 stress) all go exactly into the broken space
  of the highest degree, DG0 fields stay cell values. Written for single states (the static
  scenes; ``name``_end.bp: a series' last state); the time-stepped series are P1/DG0 fields
  already and go to XDMF (an XDMF series can be resumed after a restart, a VTX file cannot be
  appended to).

dolfinx writes each function as its own temporal collection; ``one_grid_per_step`` rewrites
that XML (the h5 data stay as they are). Files are written into the result folder's private
temporary folder and published whole.
"""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import gsh_fem.dolfinx_env  # noqa: F401

from dolfinx import fem, io

from gsh_fem.errors import InputError
from gsh_fem.io.paraview_script import write_paraview_script

if TYPE_CHECKING:
    from gsh_fem.io.output import SceneOutput

_XI = "{https://www.w3.org/2001/XInclude}include"


def _degree(f: fem.Function) -> tuple[int, bool]:
    el = f.function_space.ufl_element()
    return el.embedded_superdegree, bool(getattr(el, "discontinuous", False))


def xdmf_ready(f: fem.Function) -> fem.Function:
    """f itself if XDMF takes it (P1 of the mesh, or DG0), else interpolated to P1 / DG0."""
    deg, broken = _degree(f)
    if (broken and deg == 0) or (not broken and deg == 1):
        return f
    msh, shape = f.function_space.mesh, f.ufl_shape
    family, k = ("DG", 0) if broken else ("Lagrange", 1)
    g = fem.Function(fem.functionspace(msh, (family, k, shape) if shape else (family, k)), name=f.name)
    g.interpolate(f)
    return g


def vtx_ready(functions: Sequence[fem.Function]) -> list[fem.Function]:
    """The functions in one element (VTX's rule; DG0 fields may join any): as they are when the
    non-DG0 ones share their element, else each exactly in DG(k_max)."""
    cellwise = [_degree(f) == (0, True) for f in functions]
    others = [f for f, c in zip(functions, cellwise, strict=True) if not c]
    if not others or len({_degree(f) for f in others}) == 1:
        return list(functions)
    k = max(_degree(f)[0] for f in others)
    out = []
    for f, c in zip(functions, cellwise, strict=True):
        if c:
            out.append(f)
            continue
        shape = f.ufl_shape
        g = fem.Function(fem.functionspace(f.function_space.mesh, ("DG", k, shape) if shape else ("DG", k)))
        g.name = f.name
        g.interpolate(f)
        out.append(g)
    return out


def one_grid_per_step(src: Path, dst: Path, name: str) -> None:
    """Rewrite dolfinx's XDMF (a mesh grid, then one temporal collection per function) as one
    temporal collection ``name`` whose grid at each time holds the mesh and every field."""
    root = ET.parse(src).getroot()
    domain = root.find("Domain")
    assert domain is not None, f"{src}: no Domain"
    grids = domain.findall("Grid")
    mesh = next(g for g in grids if g.get("GridType") == "Uniform")
    topology, geometry = mesh.find("Topology"), mesh.find("Geometry")
    assert topology is not None and geometry is not None, f"{src}: no mesh"
    steps: dict[str, list[ET.Element]] = {}
    for series in grids:
        if series.get("CollectionType") != "Temporal":
            continue
        for g in series.findall("Grid"):
            time = g.find("Time")
            t = time.get("Value", "0") if time is not None else "0"
            steps.setdefault(t, []).extend(g.findall("Attribute"))
    out_root = ET.Element("Xdmf", {"Version": root.get("Version", "3.0")})
    out_domain = ET.SubElement(out_root, "Domain")
    collection = ET.SubElement(
        out_domain, "Grid", {"Name": name, "GridType": "Collection", "CollectionType": "Temporal"}
    )
    for t in sorted(steps, key=float):
        g = ET.SubElement(collection, "Grid", {"Name": f"{name}_{t}", "GridType": "Uniform"})
        g.append(topology)
        g.append(geometry)
        ET.SubElement(g, "Time", {"Value": t})
        for a in steps[t]:
            g.append(a)
    ET.indent(out_root)
    ET.ElementTree(out_root).write(dst, encoding="unicode", xml_declaration=True)


def xdmf_times(path: Path) -> list[float]:
    """The times held by an XDMF file written by dolfinx or by ``one_grid_per_step``."""
    root = ET.parse(path).getroot()
    return sorted({float(t.get("Value", "0")) for t in root.iter("Time")})


def write_fields(out: SceneOutput, name: str, functions: Sequence[fem.Function], t: float = 0.0) -> list[str]:
    """One state (at time t): ``name``.xdmf (+h5) and ``name``.bp; returns the published names."""
    msh = functions[0].function_space.mesh
    raw = out.tmp / f"{name}.raw.xdmf"
    with io.XDMFFile(out.comm, str(raw), "w") as xdmf:
        xdmf.write_mesh(msh)
        for f in functions:
            xdmf.write_function(xdmf_ready(f), t)
    _finish_xdmf(out, raw, name)
    with io.VTXWriter(out.comm, str(out.tmp / f"{name}.bp"), vtx_ready(functions)) as vtx:
        vtx.write(t)
    names = [f"{name}.xdmf", f"{name}.h5", f"{name}.bp"]
    out.publish(names)
    if "P" in {f.name for f in functions}:
        names.append(write_paraview_script(out, name, "P"))
    return names


def _finish_xdmf(out: SceneOutput, raw: Path, name: str) -> None:
    """dolfinx's XDMF at ``raw`` (its h5 named after it) -> ``name``.xdmf/.h5 in tmp."""
    if out.comm.rank == 0:
        h5 = raw.with_suffix(".h5")
        final = out.tmp / f"{name}.xdmf"
        text = raw.read_text().replace(f"{h5.name}:/", f"{name}.h5:/")
        raw.write_text(text)
        one_grid_per_step(raw, final, name)
        h5.replace(out.tmp / f"{name}.h5")
        raw.unlink()
    out.comm.Barrier()


class FieldSeries:
    """Fields over time in ``name``.xdmf (mesh written once, in the configuration at creation;
    a ``displacement`` field shows the motion: ParaView's Warp By Vector). Published by
    ``close()``, so a crashed run leaves no half-written series. ``save(prefix)`` keeps a copy
    of the series so far next to a checkpoint; ``resume=prefix`` continues that copy (a
    restarted run's file then holds every step, as the uninterrupted run's does). A resumed
    series holds the copy's steps; those written after it (before the stop) are written again."""

    def __init__(
        self,
        out: SceneOutput,
        name: str,
        functions: Sequence[fem.Function],
        resume: Path | None = None,
        picture: str | None = "P",
    ):
        self.out, self.name, self.picture = out, name, picture
        self.functions = list(functions)
        self.raw = out.tmp / f"{name}.raw.xdmf"
        self.last: float | None = None
        self.saved: list[Path] = []  # copies next to checkpoints, the last two
        if resume is not None and not Path(f"{resume}.xdmf").is_file():
            raise InputError(f"the checkpoint's copy of the field file, '{resume}.xdmf', is missing")
        if resume is not None:
            if out.comm.rank == 0:
                shutil.copyfile(f"{resume}.xdmf", self.raw)
                shutil.copyfile(f"{resume}.h5", self.raw.with_suffix(".h5"))
                stem = resume.name.rsplit("-", 1)[0]  # other copies (older, half-written): removed
                for other in resume.parent.glob(f"{stem}-*"):
                    if not other.name.startswith(f"{resume.name}."):
                        other.unlink(missing_ok=True)
            out.comm.Barrier()
            self.saved = [resume]
            times = xdmf_times(self.raw)
            self.count, self.last = len(times), (times[-1] if times else None)
            self.xdmf = io.XDMFFile(out.comm, str(self.raw), "a")
        else:
            self.xdmf = io.XDMFFile(out.comm, str(self.raw), "w")
            self.xdmf.write_mesh(self.functions[0].function_space.mesh)
            self.count = 0

    def write(self, t: float) -> None:
        """Append the fields at time t (a time not after the last written is skipped)."""
        if self.last is not None and t <= self.last:
            return
        self.last = t
        for f in self.functions:
            self.xdmf.write_function(xdmf_ready(f), t)
        self.count += 1

    def save(self, prefix: Path) -> Path:
        """Copy the series so far to ``prefix``-N.xdmf/.h5 (N: the number of steps written) and
        return that name (without suffix) for the checkpoint to record; the copy before the
        previous one is removed (the checkpoint names this copy or, if it was not replaced
        yet, the previous one). The series goes on."""
        self.xdmf.close()
        copy = prefix.with_name(f"{prefix.name}-{self.count}")
        if self.out.comm.rank == 0:
            for suffix in (".xdmf", ".h5"):
                part = Path(f"{copy}.partial{suffix}")
                shutil.copyfile(self.raw.with_suffix(suffix), part)
                part.replace(f"{copy}{suffix}")
            for old in self.saved[:-1]:
                for suffix in (".xdmf", ".h5"):
                    Path(f"{old}{suffix}").unlink(missing_ok=True)
        self.saved = [*self.saved[-1:], copy]
        self.out.comm.Barrier()
        self.xdmf = io.XDMFFile(self.out.comm, str(self.raw), "a")
        return copy

    def close(self) -> None:
        """Publish the series, its last state as VTX (``name``_end.bp) and, with ``picture``, its
        ParaView script."""
        self.xdmf.close()
        _finish_xdmf(self.out, self.raw, self.name)
        end = f"{self.name}_end.bp"
        with io.VTXWriter(self.out.comm, str(self.out.tmp / end), vtx_ready(self.functions)) as vtx:
            vtx.write(self.last if self.last is not None else 0.0)
        self.out.publish([f"{self.name}.xdmf", f"{self.name}.h5", end])
        if self.picture in {f.name for f in self.functions}:
            write_paraview_script(self.out, self.name, self.picture)


def write_end_state(out: SceneOutput, name: str, fields: dict[str, fem.Function], t: float) -> None:
    """The end state of a time-stepped run (e.g. a body built by ``dynamic.filling``):
    ``name``.xdmf and ``name``.bp with every field at time t, and the P and Y pictures."""
    write_fields(out, name, list(fields.values()), t)
    out.field_png("P.png", fields["P"], "P (Pa)")
    out.field_png("Y.png", fields["Y"], "Y (yield ratio)")
