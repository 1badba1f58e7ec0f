"""The examples/ a user starts from run as documented and say what they claim."""

import re
import subprocess
import sys

import pytest

from tests.conftest import ROOT
from tests.test_mpi import mpirun


def number(pattern, text):
    return float(re.search(pattern, text).group(1))


@pytest.mark.mpi
def test_embankment_from_a_users_gmsh_file(tmp_path):
    """A gmsh geometry of one's own, named groups, one static solve on 2 ranks: the base carries
    the weight and the surcharge, and the state is elastic (Y < 1)."""
    cmd = [mpirun(), "-n", "2", sys.executable, str(ROOT / "examples" / "embankment_static.py")]
    r = subprocess.run([*cmd, "--out", str(tmp_path / "e.msh")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "status ok" in r.stdout
    assert number(r"base reaction / weight = ([0-9.]+)", r.stdout) == pytest.approx(1.0, abs=1e-6)
    assert number(r"largest yield ratio Y = ([0-9.]+)", r.stdout) < 1.0


def test_cyclic_shear_element_test_of_ones_own():
    """Controls of one's own (a reversing shear rate at constant normal stress): the friction
    stays below the critical one and the cycles compact the sample."""
    cmd = [sys.executable, str(ROOT / "examples" / "cyclic_shear_element.py"), "--cycles", "2"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    mu, mu_c = (
        float(x) for x in re.search(r"= ([0-9.]+) \(critical friction ([0-9.]+)\)", r.stdout).groups()
    )
    assert 0.8 * mu_c < mu < mu_c
    rho0, rho1 = (float(x) for x in re.search(r"density ([0-9.]+) -> ([0-9.]+)", r.stdout).groups())
    assert rho1 > rho0 + 10
