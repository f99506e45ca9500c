"""Small specimens of each lab test, and the exact elastic answer of their networks."""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla

from mesocrete.mechanics.laws import LAW_CONTACT_FRICTION
from mesocrete.mechanics.stiffness import assemble_stiffness, free_dofs, servo_dof
from mesocrete.spec import SpecimenSpec

#: One small specimen per test: a few hundred cells, mortar and one aggregate size.
SMALL = {
    "compression": {"geometry": {"width_mm": 30.0, "height_mm": 30.0}},
    "tension": {"geometry": {"width_mm": 20.0, "height_mm": 40.0}},
    "splitting": {"geometry": {"width_mm": 40.0}},
    "bending": {"geometry": {"width_mm": 100.0, "height_mm": 30.0, "span_mm": 90.0,
                             "cell_size_mm": 2.5}},
    "biaxial": {"geometry": {"width_mm": 30.0, "height_mm": 30.0}},
}


def small_spec(test: str, aggregates: bool = True, **sections) -> SpecimenSpec:
    data = {
        "geometry": {"cell_size_mm": 2.0, "seed": 5, **SMALL[test]["geometry"],
                     **sections.pop("geometry", {})},
        "aggregates": {"enabled": aggregates,
                       "grading": [{"diameter_mm": 6.0, "percent": 100.0}],
                       "area_fraction": 0.3},
        "loading": {"test": test},
    }
    for key, value in sections.items():
        data[key] = {**data.get(key, {}), **value}
    return SpecimenSpec.model_validate(data)


def exact_elastic(network, control: float):
    """The exact elastic state of the network at control displacement `control` (mm), by
    sparse direct solves: the driven plates moved by control·drive, the fixed plates held;
    the points of compression-only contacts that open are taken out and those that close
    put back, and the system solved again until the set stops changing (the contact
    problem's exact answer, an active-set iteration); a friction
    contact with μ = 0 carries no shear. The biaxial servo plate: the combination of the
    solve with the plate held and the one with the plate moved that holds its force at
    servo_ratio × the control reaction.

    Returns (u (3·n_bodies,), control reaction R, force on the servo plate along its push)."""
    size = 3 * network.n_bodies
    contact = network.per_spring(np.arange(network.n_edges) >= network.n_facets)
    law = network.per_spring(network.law)
    compression_only = contact & (law != 0)
    lifted = np.zeros(network.n_springs, bool)
    no_shear = contact & (law == LAW_CONTACT_FRICTION) & (network.per_spring(network.tan_friction) == 0)
    kn_all, ks_all = network.per_spring(network.kn), network.per_spring(network.ks)
    free = free_dofs(network)
    servo = servo_dof(network)
    for _ in range(50):
        kn = np.where(lifted, 0.0, kn_all)
        # a bonded contact keeps its shear when it lifts off (laws.py); friction has none
        ks = np.where((lifted & (law == LAW_CONTACT_FRICTION)) | no_shear, 0.0, ks_all)
        stiffness = assemble_stiffness(network, kn, ks)
        cases = [np.zeros(size)]
        cases[0][3 * network.driven[:, None] + np.arange(3)] = control * network.drive
        if servo is not None:
            moved = np.zeros(size)
            moved[3 * network.servo_body + np.arange(3)] = network.servo_direction
            cases.append(moved)
        solved = []
        for u in cases:
            prescribed = np.setdiff1d(np.arange(size), free)
            rhs = -stiffness[free][:, prescribed] @ u[prescribed]
            u = u.copy()
            u[free] = spla.spsolve(stiffness[free][:, free].tocsc(), rhs)
            solved.append(u)
        if servo is not None:
            r1, p1 = _measures(network, stiffness, solved[0])
            r2, p2 = _measures(network, stiffness, solved[1])
            x = (network.servo_ratio * r1 - p1) / (p2 - network.servo_ratio * r2)
            u = solved[0] + x * solved[1]
        else:
            u = solved[0]
        # active set: a point is out of contact where it opens, back in where it closes
        now_lifted = compression_only & (normal_deformation(network, u) > 0)
        if np.array_equal(now_lifted, lifted):
            break
        lifted = now_lifted
    reaction, pushed = _measures(network, stiffness, u)
    return u, reaction, pushed


def _measures(network, stiffness, u):
    force = (stiffness @ u).reshape(-1, 3)        # force each body exerts on the springs
    reaction = float(np.sum(network.drive * force[network.driven]))
    pushed = 0.0
    if network.servo_body >= 0:
        pushed = float(np.dot(network.servo_direction, force[network.servo_body]))
    return reaction, pushed


def normal_deformation(network, u):
    """(n_springs,) normal deformation of each integration point (opening > 0)."""
    d = u.reshape(-1, 3)
    a, b = network.per_spring(network.body_a), network.per_spring(network.body_b)
    normal = network.per_spring(network.normal)
    ax = d[a, 0] - d[a, 2] * network.lever_a[:, 1]
    ay = d[a, 1] + d[a, 2] * network.lever_a[:, 0]
    bx = d[b, 0] - d[b, 2] * network.lever_b[:, 1]
    by = d[b, 1] + d[b, 2] * network.lever_b[:, 0]
    return (bx - ax) * normal[:, 0] + (by - ay) * normal[:, 1]
