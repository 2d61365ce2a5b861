"""The engine package: what ``import rodmag`` loads, its version, and the element arrays."""

import subprocess
import sys

import numpy as np
import pytest

import rodmag as rm
from rodmag.element import ElementArrays


def test_import_loads_only_the_engine():
    code = ("import sys, rodmag; "
            "print(' '.join(m for m in sys.modules if m.split('.')[0] in "
            "('lattices', 'validation', 'meshio', 'matplotlib', 'trimesh', 'pandas', 'dask') "
            "or m.startswith('rodmag.app')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.split() == []


def test_version():
    assert isinstance(rm.__version__, str) and rm.__version__


@pytest.fixture
def system():
    c = rm.cantilever(10e-3, rm.RectSection(1e-3, 0.5e-3), rm.Material(1e5, 1e7), elements=5,
                      magnetization=[1e5, 2e4, 0])
    return rm.System(c.network, rm.UniformField([0, 0, 0.01]))


def test_element_arrays_shapes(system):
    el = system.elements
    assert isinstance(el, ElementArrays)
    n = 5
    assert el.connectivity.shape == (n, 2) and el.connectivity.dtype == np.int64
    assert el.reference_triad_a.shape == el.reference_triad_b.shape == (n, 3, 3)
    assert el.reference_length.shape == el.axial_magnetic_moment.shape == (n,)
    for name in ("reference_relative_translation", "reference_relative_rotation",
                 "stretch_shear_stiffness", "bend_twist_stiffness", "carried_magnetic_moment"):
        assert getattr(el, name).shape == (n, 3), name
    np.testing.assert_allclose(el.reference_length.sum(), 10e-3, rtol=1e-14)
    np.testing.assert_array_equal(el.rod_index, 0)
    # continuum model: the axial magnetization is not carried with the section
    assert np.all(el.carried_magnetic_moment[:, 0] == 0.0)
    assert np.all(el.axial_magnetic_moment > 0.0)
