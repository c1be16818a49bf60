"""What ParaView shows of a run's snapshots, rendered headless with VTK's own XDMF reader (ParaView's).

    python scripts/paraview_screenshot.py [--run RUN_DIR] [--out docs/paraview_screenshot.png]

Without ``--run`` it first runs the paper's flow for 0.1 s at 64^3 with
20 000 case-I particles, writing a snapshot at the end. The picture: the
velocity magnitude on the plane ``z = L/2`` and the particles within a slab
around it, coloured by their speed, read from ``snapshots/velocity.xdmf``
and ``snapshots/particles_<cloud>.xdmf`` at their last time.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def make_run(out: Path) -> Path:
    from stocoll.config import load_config
    from stocoll.simulation import Simulation

    cfg = load_config("hit", ["run.stop_time=0.1", "output.snapshots=148", "output.particle_snapshots=148",
                              'output.snapshot_format="xdmf"', "output.checkpoint=0"])
    cfg.particles = [load_config("case1").particles[0].model_copy(update={"volume_fraction": None, "count": 20_000})]
    sim = Simulation(cfg, run_dir=out, overwrite=True)
    sim.run(progress=False)
    return out


def render(run: Path, png: Path, size=(1000, 800)) -> None:
    import vtk
    from vtkmodules.vtkIOXdmf2 import vtkXdmfReader

    snap = run / "snapshots"
    field = vtkXdmfReader()
    field.SetFileName(str(snap / "velocity.xdmf"))
    field.UpdateInformation()
    times = field.GetOutputInformation(0).Get(vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    field.UpdateTimeStep(times[-1])
    image = field.GetOutputDataObject(0)
    image.GetPointData().SetActiveVectors("velocity")
    (x0, x1, y0, y1, z0, z1) = image.GetBounds()
    zc = 0.5 * (z0 + z1)

    magnitude = vtk.vtkArrayCalculator()
    magnitude.SetInputData(image)
    magnitude.AddVectorArrayName("velocity")
    magnitude.SetFunction("mag(velocity)")
    magnitude.SetResultArrayName("|u|")
    plane = vtk.vtkPlane()
    plane.SetOrigin(0, 0, zc)
    plane.SetNormal(0, 0, 1)
    cut = vtk.vtkCutter()
    cut.SetInputConnection(magnitude.GetOutputPort())
    cut.SetCutFunction(plane)
    cut.Update()
    lo, hi = cut.GetOutput().GetPointData().GetArray("|u|").GetRange()
    lut = vtk.vtkLookupTable()
    lut.SetHueRange(0.66, 0.0)
    lut.Build()
    slice_map, slice_actor = _coloured(vtk, cut, "|u|", (lo, hi), lut)

    clouds = sorted(snap.glob("particles_*.xdmf"))
    reader = vtkXdmfReader()
    reader.SetFileName(str(clouds[0]))
    reader.UpdateInformation()
    reader.UpdateTimeStep(times[-1])
    points = reader.GetOutputDataObject(0)
    slab = vtk.vtkExtractGeometry()
    box = vtk.vtkBox()
    box.SetBounds(x0, x1, y0, y1, zc - 0.05 * (z1 - z0), zc + 0.05 * (z1 - z0))
    slab.SetImplicitFunction(box)
    slab.SetInputData(points)
    speed = vtk.vtkArrayCalculator()
    speed.SetInputConnection(slab.GetOutputPort())
    speed.AddVectorArrayName("velocity")
    speed.SetFunction("mag(velocity)")
    speed.SetResultArrayName("|v|")
    glyph = vtk.vtkVertexGlyphFilter()
    glyph.SetInputConnection(speed.GetOutputPort())
    gray = vtk.vtkLookupTable()
    gray.SetSaturationRange(0, 0)
    gray.SetValueRange(0.2, 1.0)
    gray.Build()
    _, point_actor = _coloured(vtk, glyph, "|v|", (lo, hi), gray)
    point_actor.GetProperty().SetPointSize(4)
    point_actor.SetPosition(0, 0, 1e-3 * (z1 - z0))  # just above the slice

    bar = vtk.vtkScalarBarActor()
    bar.SetLookupTable(slice_map.GetLookupTable())
    bar.SetTitle("speed [m/s]")
    bar.SetNumberOfLabels(5)
    title = vtk.vtkTextActor()
    title.SetInput(f"fluid speed on z = L/2, particles within 0.05 L of it (grey: their speed), t = {times[-1]:.3g} s\n"
                   f"read by VTK's XDMF reader from {snap.name}/velocity.xdmf and {snap.name}/{clouds[0].name}")
    title.GetTextProperty().SetFontSize(16)
    title.SetPosition(10, size[1] - 50)

    ren = vtk.vtkRenderer()
    ren.SetBackground(1, 1, 1)
    for actor in (slice_actor, point_actor, bar, title):
        ren.AddActor(actor)
    title.GetTextProperty().SetColor(0, 0, 0)
    bar.GetTitleTextProperty().SetColor(0, 0, 0)
    bar.GetLabelTextProperty().SetColor(0, 0, 0)
    window = vtk.vtkRenderWindow()
    window.SetOffScreenRendering(1)
    window.SetSize(*size)
    window.AddRenderer(ren)
    ren.ResetCamera()
    window.Render()
    grab = vtk.vtkWindowToImageFilter()
    grab.SetInput(window)
    grab.Update()
    writer = vtk.vtkPNGWriter()
    png.parent.mkdir(parents=True, exist_ok=True)
    writer.SetFileName(str(png))
    writer.SetInputConnection(grab.GetOutputPort())
    writer.Write()
    print(f"written: {png} ({points.GetNumberOfPoints()} particles in the file, "
          f"{slab.GetOutput().GetNumberOfPoints()} drawn; |u| in {lo:.3g}..{hi:.3g} m/s)")


def _coloured(vtk, source, array: str, scalar_range, lut):
    """A mapper and actor drawing ``source`` coloured by its point array ``array``."""
    mapper = vtk.vtkPolyDataMapper()
    mapper.SetInputConnection(source.GetOutputPort())
    mapper.SetScalarModeToUsePointFieldData()
    mapper.SelectColorArray(array)
    mapper.SetScalarRange(*scalar_range)
    mapper.SetLookupTable(lut)
    actor = vtk.vtkActor()
    actor.SetMapper(mapper)
    return mapper, actor


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--run", type=Path, help="a run directory with XDMF snapshots (default: make one)")
    ap.add_argument("--out", type=Path, default=Path("docs/paraview_screenshot.png"))
    args = ap.parse_args(argv)
    run = args.run or make_run(Path("runs/paraview-demo"))
    render(run, args.out)


if __name__ == "__main__":
    main()
