"""Biaxial (plane-strain) compression of a dense sample: one shear band (issue: shear bands).

Its own module: the longest test of the suite (about 3.5 minutes), so that the two pytest
workers (``--dist loadfile``) can share the rest of the scenes' tests around it."""

import numpy as np
import pytest

from tests.test_dynamic_scenes import REGULARISED, scene


def test_biaxial_scene_forms_one_band_at_roscoes_angle(tmp_path, pictures):
    """The scene at its defaults but rtol 1e-4 (24 x 72 mm, dense 1570, 100 kPa, a dented side, h = l_g)
    with the gradient energies and the plastic continuation, on 1 rank (2 ranks agree to 4e-7 in
    the width: docs/dynamics.md; one rank keeps the parallel test run from oversubscribing the
    cores): it peaks at the uniform element test's q/p to 0.5% (a little earlier: the dent's
    region softens first), then one
    band forms, late (half of the shearing in 20% of the area at 7-10% strain), at 45 deg from
    the vertical to 1 deg (Roscoe's angle at the critical state's zero dilatancy; Coulomb's:
    25 deg), 10-12 d wide (11.3 here at rtol 1e-4, 3e-5 and 1e-5, 11.1 / 10.7 d on 1.33 / 1 mm:
    benchmarks/biaxial_bands.py; measured 10-20 d50), and the sample softens faster than the
    uniform test. (Without the lengths and the continuation it stops at 0.55%; a 1:2 sample
    forms no single band.)"""
    from gsh_fem.homogeneous import soil_tests
    from gsh_fem.material import load_material

    # rtol 1e-4 (default 1e-5): 181 accepted steps instead of 207 at 3e-5 and 283 at 1e-5; the
    # band 11.35 d wide at 45.6 deg over 26 rows (3e-5: 11.33 d); the Jacobian kept while Newton
    # contracts by 0.3 (not 0.1): 0.78 of the time, the band to 1e-6
    rc, s = scene("biaxial", 1, tmp_path, *REGULARISED, "--jacobian-reuse", "0.3", "--rtol", "1e-4")
    assert rc == 0 and s["status"] == "ok", s.get("message")
    r = s["results"]
    ref = soil_tests.drained_triaxial(load_material(), 1570.0, 1e5, 1e-3, 0.15, plane_strain=True)
    qp_ref = ref["q"] / ref["p"]
    assert r["peak"]["q_over_p"] == pytest.approx(qp_ref.max(), rel=5e-3)
    assert 0.019 < r["peak"]["axial_strain"] < ref["axial_strain"][np.argmax(qp_ref)]
    band = r["band"]
    assert band is not None and band["rows"] >= 20, band
    assert abs(abs(band["angle_deg"]) - 45.0) < 1.0 and r["angles_deg"]["coulomb"] < 30
    assert 10.0 < band["width_d"] < 12.0
    assert r["v_s_share_of_top_20pc_area"] > 0.7 and 0.07 < r["strain_at_v_s_share_0.5"] < 0.10
    # read along the run (--band-strains 0.08,0.12,0.14) at the first step past each: the band
    # of the end already there at 12% (h = 2 mm, the benchmark's run: -46.3 deg, 11.45 d)
    along = r["bands_along"]
    assert sorted(along) == ["0.08", "0.12", "0.14"]
    assert all(0 <= along[k]["axial_strain"] - float(k) < 5e-3 for k in along)
    at_12 = along["0.12"]["band"]
    assert abs(at_12["angle_deg"] - band["angle_deg"]) < 1.5
    assert at_12["width_d"] == pytest.approx(band["width_d"], rel=0.05)
    c = np.genfromtxt(tmp_path / "biaxial" / "curves.csv", delimiter=",", names=True)
    at = 0.12
    qp_fem = np.interp(at, c["axial_strain"], c["q"] / c["p"])
    assert qp_fem < 0.95 * np.interp(at, ref["axial_strain"], qp_ref)
    for f in ("biaxial.png", "v_s.png", "curves.csv", "band.csv", "localisation.csv", "fields.xdmf"):
        assert (tmp_path / "biaxial" / f).stat().st_size > 0


def test_a_band_strip_meshes_finer_along_the_line_through_the_dent_only():
    """``BandStrip``: cells within the strip's half width of the line through the dent at -45 deg
    have its size (the median longest edge to 5%, none 30% above it), those beyond the strip
    and its graded margin the sample's h; bad strips are refused."""
    from mpi4py import MPI

    from gsh_fem.errors import InputError
    from gsh_fem.meshes.biaxial import GROWTH, BandStrip, biaxial_sample

    W, H, h = 0.024, 0.072, 0.002
    strip = BandStrip(0.0005, -45.0, 0.004)
    dom = biaxial_sample(MPI.COMM_WORLD, W, H, h, dent=4e-4, strip=strip)
    mesh = dom.mesh
    tdim = mesh.topology.dim
    n = mesh.topology.index_map(tdim).size_local
    sizes = mesh.h(tdim, np.arange(n, dtype=np.int32))  # longest edge
    mid = mesh.geometry.x[mesh.geometry.dofmaps[0][:n]].mean(axis=1)
    a = np.radians(strip.angle_deg)
    dist = np.abs(mid[:, 0] * np.cos(a) - (mid[:, 1] - H / 2) * np.sin(a))
    inside = dist < strip.half_width - h
    outside = dist > strip.half_width + (h - strip.h) / GROWTH + h
    assert inside.sum() > 500 and outside.sum() > 200
    assert np.median(sizes[inside]) == pytest.approx(strip.h, rel=0.05)
    assert sizes[inside].max() < 1.3 * strip.h
    assert np.median(sizes[outside]) == pytest.approx(h, rel=0.05)
    assert dom.describe()["band_strip"] == {"h": 0.0005, "angle_deg": -45.0, "half_width": 0.004}
    with pytest.raises(InputError, match="cell size 0.003 must be below the mesh size"):
        biaxial_sample(MPI.COMM_WORLD, W, H, h, strip=BandStrip(0.003))
    with pytest.raises(InputError, match="half width 0.03 must be at most W"):
        biaxial_sample(MPI.COMM_WORLD, W, H, h, strip=BandStrip(0.001, half_width=0.03))
