"""A ParaView script next to each field file: ``pvpython results/<scene>/<name>_paraview.py``
draws the scene's main picture in ParaView (the field at the last time, on the body deformed by
its displacement where the file has one, the colour range chosen as the PNGs' is), and writes
``<name>_paraview.png`` beside it. A starting point for one's own pictures: the script is
short, plain ParaView Python, and needs nothing from gsh-fem (ParaView's own Python runs it).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from gsh_fem.io.output import SceneOutput

TEMPLATE = '''"""{scene}: {field} from {file} in ParaView (written by gsh-fem).

Run:  pvpython {script}          (or pvbatch; xvfb-run -a pvpython ... without a display)
Writes {png} next to this script: {field} at the last time{warp_text}.
"""

from pathlib import Path

import numpy as np
from paraview import servermanager
from paraview.simple import (
    ColorBy, GetActiveViewOrCreate, GetColorTransferFunction, OpenDataFile, SaveScreenshot, Show,
    WarpByVector,
)
from vtk.numpy_interface import dataset_adapter as dsa

FIELD, WARP, STRETCH, QUANTILE = "{field}", {warp}, {stretch}, {quantile}
here = Path(__file__).resolve().parent
reader = OpenDataFile(str(here / "{file}"))
times = list(reader.TimestepValues) if hasattr(reader.TimestepValues, "__len__") else [0.0]
view = GetActiveViewOrCreate("RenderView")
view.ViewTime = times[-1] if times else 0.0
reader.UpdatePipeline(view.ViewTime)
data = dsa.WrapDataObject(servermanager.Fetch(reader))
values = np.asarray(data.CellData[FIELD]).ravel()

# the colour range: the values' range, unless a few cells stretch it (as the PNGs: clipped to
# the 1-99 % quantiles when the rest widens the range by more than half of it)
lo, hi = float(values.min()), float(values.max())
qlo, qhi = (float(q) for q in np.quantile(values, [QUANTILE, 1 - QUANTILE]))
span = max(qhi - qlo, 1e-300)
low = qlo if qlo - lo > STRETCH * span else lo
high = qhi if hi - qhi > STRETCH * span else hi

source, caption = reader, FIELD
if WARP and "displacement" in reader.PointData.keys():
    points = np.asarray(data.Points)
    size = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    d = float(np.abs(np.asarray(data.PointData["displacement"])).max())
    scale = 0.05 * size / d if d > 0 else 1.0  # the largest displacement drawn as 5 % of the body
    source = WarpByVector(Input=reader, Vectors=["POINTS", "displacement"], ScaleFactor=scale)
    caption += f" (displacement x {{scale:.3g}})"
display = Show(source, view)
ColorBy(display, ("CELLS", FIELD))
lut = GetColorTransferFunction(FIELD)
lut.ApplyPreset("Viridis (matplotlib)", True)
lut.RescaleTransferFunction(low, high)
display.SetScalarBarVisibility(view, True)
view.OrientationAxesVisibility = 1
view.AxesGrid.Visibility = 1
view.AxesGrid.XTitle, view.AxesGrid.YTitle, view.AxesGrid.ZTitle = "x (m)", "y (m)", "z (m)"
bounds = data.GetBounds()
flat = bounds[5] - bounds[4] < 1e-12 * max(bounds[1] - bounds[0], bounds[3] - bounds[2])
if flat:
    view.InteractionMode = "2D"
    view.CameraPosition = [0.5 * (bounds[0] + bounds[1]), 0.5 * (bounds[2] + bounds[3]), 10.0]
    view.CameraFocalPoint = [0.5 * (bounds[0] + bounds[1]), 0.5 * (bounds[2] + bounds[3]), 0.0]
    view.CameraViewUp = [0.0, 1.0, 0.0]
else:
    view.CameraPosition = [1.0, -1.5, 1.0]
    view.CameraFocalPoint = [0.0, 0.0, 0.0]
    view.CameraViewUp = [0.0, 0.0, 1.0]
view.ResetCamera()
SaveScreenshot(str(here / "{png}"), view, ImageResolution=[1200, 900])
print(f"{{here / '{png}'}}: {{caption}} at t = {{view.ViewTime:g}}, colours {{low:.4g}} to {{high:.4g}}")
'''


def write_paraview_script(out: SceneOutput, name: str, field: str = "P", warp: bool = True) -> str:
    """``name``_paraview.py for the field file ``name``.xdmf of ``out`` (rank 0 writes, it is
    published whole); returns its file name."""
    from gsh_fem.io.pictures import CLIP_QUANTILE, STRETCH

    script, png = f"{name}_paraview.py", f"{name}_paraview.png"
    text = TEMPLATE.format(
        scene=out.scene,
        field=field,
        file=f"{name}.xdmf",
        script=script,
        png=png,
        warp=warp,
        warp_text=", on the body deformed by the displacement" if warp else "",
        stretch=STRETCH,
        quantile=CLIP_QUANTILE,
    )
    if out.comm.rank == 0:
        (out.tmp / script).write_text(text)
    out.publish([script])
    return script
