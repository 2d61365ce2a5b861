"""The Newton solver's factors share the element tangents' storage at the default settings
(``rodmag.linsolve.FactorWorkspace``, ``System._tangent_workspace``) on the paper's arrays:
every supernodal factorisation of a solve writes into it instead of a fresh array."""

import numpy as np
import pytest

import lattices as lt
import rodmag as rm
from rodmag import linsolve
from validation.planar import paper_material, planar_network


@pytest.mark.parametrize(("cells", "elements_per_strut"), [(12, 8), (25, 2)])
def test_every_supernodal_factor_of_a_solve_writes_into_the_tangents_storage(
        monkeypatch, cells, elements_per_strut):
    # fewer elements per strut: fewer element tangents for the factor's values
    geo = lt.tile(lt.paper_magnetic_cell(t=1e-3), cells, cells)
    net, _ = planar_network(geo, paper_material(), elements_per_strut=elements_per_strut,
                            magnetization=lt.paper_pattern())
    takes, kernels = [], []
    take, ldl = linsolve.FactorWorkspace._take, linsolve._ldl

    def spy_take(self, n):
        out = take(self, n)
        takes.append((n, out is not None))
        return out

    def spy_ldl(K, *args, **kwargs):
        f = ldl(K, *args, **kwargs)
        kernels.append(f.kernel)
        return f

    monkeypatch.setattr(linsolve.FactorWorkspace, "_take", spy_take)
    monkeypatch.setattr(linsolve, "_ldl", spy_ldl)
    res = rm.solve(net, rm.UniformField([0.0, 0.04, 0.0]), steps=1)
    assert res.converged
    # the tangent's pattern is large enough for the supernodal kernel by default (the
    # relaxation's may be node-blocked, which takes no workspace)
    assert kernels[0] == "supernodal"
    assert len(takes) == kernels.count("supernodal") and all(ok for _, ok in takes)
    S = res.system
    assert np.shares_memory(S._ke, S._ke_store)
    # the storage holds the largest of the tangents and the factors, no more
    assert S._ke_store.size == max(S._ke.size, max(n for n, _ in takes))
