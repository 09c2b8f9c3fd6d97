"""Wheelset geometry, meridian mesh and bad-input errors (references: closed-form volumes of
annular cylinders; Table 1 mass 1375 kg; mesh topology)."""
import math

import numpy as np
import pytest

from fe_import.geometry import GeometryError, WheelsetGeometry
from fe_import.meridian import build_meridian_mesh


def _analytic_mass(g):
    """Mass from the dimensions written out here (independent of Geometry.blocks()):
    axle sections, wheel hub/web/rim/flange, disc hub/web/ring (smeared ring density)."""
    rho = g.density_kg_m3
    cyl = lambda r0, r1, L, d=rho: d * math.pi * (r1 ** 2 - r0 ** 2) * L
    axle = (cyl(0, g.central_disc_seat_diameter_m / 2, 2 * g.central_disc_seat_half_length_m)
            + 2 * cyl(0, g.body_diameter_m / 2, g.side_disc_seat_start_m - g.central_disc_seat_half_length_m)
            + 2 * cyl(0, g.side_disc_seat_diameter_m / 2, g.side_disc_seat_end_m - g.side_disc_seat_start_m)
            + 2 * cyl(0, g.transition_diameter_m / 2, g.transition_end_m - g.side_disc_seat_end_m)
            + 2 * cyl(0, g.wheel_seat_diameter_m / 2, g.wheel_seat_end_m - g.transition_end_m)
            + 2 * cyl(0, g.collar_diameter_m / 2, g.collar_end_m - g.wheel_seat_end_m)
            + 2 * cyl(0, g.journal_diameter_m / 2, g.axle_end_m - g.collar_end_m))
    wheel = (cyl(g.wheel_seat_diameter_m / 2, g.wheel_hub_outer_radius_m, g.wheel_hub_width_m)
             + cyl(g.wheel_hub_outer_radius_m, g.wheel_rim_inner_radius_m, g.wheel_web_thickness_m)
             + cyl(g.wheel_rim_inner_radius_m, g.wheel_radius_m, g.wheel_rim_width_m)
             + cyl(g.wheel_radius_m, g.wheel_radius_m + g.wheel_flange_height_m, g.wheel_flange_width_m))
    disc = (cyl(g.central_disc_seat_diameter_m / 2, g.disc_hub_outer_radius_m, g.disc_hub_width_m)
            + cyl(g.disc_hub_outer_radius_m, g.disc_ring_inner_radius_m, g.disc_web_thickness_m)
            + cyl(g.disc_ring_inner_radius_m, g.disc_outer_diameter_m / 2, g.disc_ring_width_m,
                  g.disc_ring_density_kg_m3))
    return axle, wheel, disc, axle + 2 * wheel + 3 * disc


def test_default_mass_matches_table1():
    g = WheelsetGeometry()
    axle, wheel, disc, total = _analytic_mass(g)
    # Table 1 of the publication: 1375 kg; the issue allows +-1 %.
    assert abs(total - 1375.0) / 1375.0 < 0.01
    # axle sections are the reference-data ones unchanged: their mass is 392 kg (reference data
    # section 5 quotes 392 kg, rounded to the kg -> 0.5 kg tolerance)
    assert abs(axle - 392.0) < 0.5
    # the blocks used by the mesh give the same mass as the dimensions written out here
    parts = g.part_masses_kg()
    assert parts["total"] == pytest.approx(total, rel=1e-12)


def test_mesh_integrates_mass_and_is_conforming():
    from skfem import Basis, ElementQuad1, Functional, asm

    g = WheelsetGeometry()
    mer = build_meridian_mesh(g)
    m = mer.mesh
    assert np.all(m.p[0] >= 0.0)
    # conforming (no hanging nodes): no mesh vertex lies strictly inside any element edge
    fa, fb = m.p[:, m.facets[0]], m.p[:, m.facets[1]]
    lo, hi = np.minimum(fa, fb), np.maximum(fa, fb)
    for k in range(0, m.p.shape[1], 500):
        q = m.p[:, k:k + 500, None]
        on_line = (((np.abs(q[0] - lo[0]) < 1e-12) & (np.abs(hi[0] - lo[0]) < 1e-12)
                    & (q[1] > lo[1] + 1e-12) & (q[1] < hi[1] - 1e-12))
                   | ((np.abs(q[1] - lo[1]) < 1e-12) & (np.abs(hi[1] - lo[1]) < 1e-12)
                      & (q[0] > lo[0] + 1e-12) & (q[0] < hi[0] - 1e-12)))
        assert not on_line.any()
    b = Basis(m, ElementQuad1())
    rho = np.array([mt.density_kg_m3 for mt in mer.materials])[mer.material_index]

    @Functional
    def mass(w):
        return 2 * np.pi * w.x[0] * w.rho

    M = asm(mass, b, rho=np.repeat(rho[:, None], b.X.shape[1], 1))
    # integration of the axisymmetric mesh must reproduce the analytic mass to round-off
    # (rectangular cells exactly cover the rectangular blocks; Gauss rule exact for r)
    assert M == pytest.approx(_analytic_mass(g)[3], rel=1e-10)
    # all cells are axis-aligned rectangles (straight edges, the 3-D revolve relies on it)
    P = m.p[:, m.t]
    for a, c in ((0, 1), (1, 2), (2, 3), (3, 0)):
        d = P[:, c] - P[:, a]
        assert np.all((np.abs(d[0]) < 1e-14) | (np.abs(d[1]) < 1e-14))


def test_mesh_size_parameter_refines():
    g = WheelsetGeometry()
    coarse = build_meridian_mesh(g, 0.03).mesh.t.shape[1]
    fine = build_meridian_mesh(g, 0.015).mesh.t.shape[1]
    assert fine > 2.0 * coarse  # forced breakpoint intervals keep part of the grid fixed
    with pytest.raises(ValueError, match="element_size_m"):
        build_meridian_mesh(g, 0.0)


@pytest.mark.parametrize("kw, name", [
    ({"body_diameter_m": -0.147}, "body_diameter_m"),
    ({"wheel_radius_m": 0.0}, "wheel_radius_m"),
    ({"poisson_ratio": 0.6}, "poisson_ratio"),
    ({"side_disc_seat_start_m": 0.05}, "side_disc_seat_start_m"),  # seat inside the central seat
    ({"side_disc_centre_y_m": 0.62}, "side_disc_centre_y_m"),  # disc hub off its seat
    ({"disc_hub_width_m": 0.30}, "disc_hub_width_m"),  # wider than the central seat
    ({"wheel_hub_centre_y_m": 0.55}, "wheel_hub_centre_y_m"),  # wheel hub off the wheel seat
    ({"side_disc_seat_start_m": 0.44, "side_disc_seat_end_m": 0.59, "side_disc_centre_y_m": 0.52,
      "disc_ring_width_m": 0.35}, "overlaps the side disc"),  # wheel rim overlapping a side disc
    ({"wheel_back_to_back_m": 0.9}, "contact_y_m"),  # contact no longer on the moved tread
    ({"disc_ring_width_m": 0.5}, "disc_ring_width_m"),
    ({"contact_y_m": 0.9}, "contact_y_m"),
    ({"journal_centre_y_m": 1.2}, "journal_centre_y_m"),
    ({"disc_outer_diameter_m": 0.3}, "disc_outer_diameter_m"),
])
def test_bad_geometry_is_rejected_naming_the_parameter(kw, name):
    with pytest.raises(GeometryError, match=name):
        WheelsetGeometry(**kw)


def test_from_dict():
    g = WheelsetGeometry.from_dict({"body_diameter_m": 0.16})
    assert g.body_diameter_m == 0.16
    with pytest.raises(GeometryError, match="unknown"):
        WheelsetGeometry.from_dict({"body_diameter": 0.16})
    with pytest.raises(GeometryError, match="body_diameter_m"):
        WheelsetGeometry.from_dict({"body_diameter_m": "thick"})
    assert WheelsetGeometry.from_dict(WheelsetGeometry().to_dict()) == WheelsetGeometry()
    hash(WheelsetGeometry())  # frozen, hashable


def test_axle_radius_outside_axle():
    with pytest.raises(GeometryError, match="y = 1.5"):
        WheelsetGeometry().axle_radius_at(1.5)
