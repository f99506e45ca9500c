"""The network's linear (uncracked) stiffness matrix and the stable time step.

The explicit solver never needs the matrix to run; it is assembled here for three jobs:
  * the stable time step: Gershgorin's bound on the largest eigenvalue of M⁻¹K gives a
    rigorous (conservative) limit dt ≤ 2/ω_max for central differences;
  * the elastic analysis of the rate method and of CMOD control (their loading period,
    first cracking, static field and CMOD ratio): `first_load_stiffness`, the matrix
    without the frictionless contacts' shear;
  * verification: `scipy.sparse.linalg.spsolve` on the same network gives the exact
    elastic answer the explicit solver must reproduce (tests/mechanics).

DOF ordering: 3·body + (0: u, 1: v, 2: θ).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..spec import SpecimenSpec
from .laws import LAW_CONTACT_FRICTION
from .network import Network


def _body_operator(lever: np.ndarray) -> np.ndarray:
    """(n, 2, 3): maps (u, v, θ) of a body to the displacement of a point at `lever`."""
    n = len(lever)
    operator = np.zeros((n, 2, 3))
    operator[:, 0, 0] = 1.0
    operator[:, 1, 1] = 1.0
    operator[:, 0, 2] = -lever[:, 1]
    operator[:, 1, 2] = lever[:, 0]
    return operator


def assemble_stiffness(network: Network, kn: np.ndarray | None = None,
                       ks: np.ndarray | None = None) -> sp.csr_matrix:
    """Global stiffness (3·n_bodies square, CSR) of all springs in their elastic state.

    Plate contacts are included with their compressive stiffness (valid while in contact).
    kn, ks (n_springs,): other stiffnesses per integration point (e.g. zero for the points
    of a contact that has lifted off); default the network's.
    """
    n = network.per_spring(network.normal)
    t = np.column_stack([-n[:, 1], n[:, 0]])
    kn = network.per_spring(network.kn) if kn is None else kn
    ks = network.per_spring(network.ks) if ks is None else ks
    local = (kn[:, None, None] * n[:, :, None] * n[:, None, :]
             + ks[:, None, None] * t[:, :, None] * t[:, None, :])
    op_a = _body_operator(network.lever_a)
    op_b = _body_operator(network.lever_b)
    # δ = B_b q_b − B_a q_a ;  K_xy = s_x s_y B_xᵀ K_l B_y with s_a = −1, s_b = +1
    blocks = {
        ("a", "a"): np.einsum("nki,nkl,nlj->nij", op_a, local, op_a),
        ("b", "b"): np.einsum("nki,nkl,nlj->nij", op_b, local, op_b),
        ("a", "b"): -np.einsum("nki,nkl,nlj->nij", op_a, local, op_b),
    }
    blocks[("b", "a")] = np.transpose(blocks[("a", "b")], (0, 2, 1))
    body = {"a": network.per_spring(network.body_a), "b": network.per_spring(network.body_b)}
    rows, cols, vals = [], [], []
    local_index = np.arange(3)
    for (x, y), block in blocks.items():
        r = 3 * body[x][:, None, None] + local_index[None, :, None]
        c = 3 * body[y][:, None, None] + local_index[None, None, :]
        rows.append(np.broadcast_to(r, block.shape).ravel())
        cols.append(np.broadcast_to(c, block.shape).ravel())
        vals.append(block.ravel())
    size = 3 * network.n_bodies
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(size, size)).tocsr()


#: The plates hold the specimen where the stiffest rigid motion of all its cells is at
#: most this many times as stiff as the softest (rounding leaves the facets' share of a
#: rigid motion near 1e-13 of the contacts').
HELD_STIFFNESS_RATIO = 1e8


def first_load_stiffness(network: Network,
                         full: sp.csr_matrix | None = None) -> sp.csr_matrix:
    """The elastic stiffness the loading first meets: assemble_stiffness without the
    shear stiffness of the frictionless plate contacts (Coulomb friction at μ = 0: the
    bending supports' roller and loading head, every plate of a spec at μ = 0), which
    slide from the first step. With it a notched beam would be an arch: its roller held
    sideways, the bottom compressed by the thrust, its first crack at twice the
    deflection it cracks at. Contact points that lift off under the load are kept (on
    a small beam 4 of 8; its first cracking is then 2 % from the exact contact
    solution's, tests/lab_tests/test_elastic.py).

    Where the plates alone would then not hold the specimen (between two frictionless
    plates a compression specimen may slide sideways as a whole) the contacts keep it:
    a load along the axis does not move that way, and the matrix must stay definite.
    full: assemble_stiffness(network), when the caller has it."""
    sliding = network.per_spring((network.law == LAW_CONTACT_FRICTION)
                                 & (network.tan_friction == 0.0))
    if full is None:
        full = assemble_stiffness(network)
    if not sliding.any():
        return full
    released = assemble_stiffness(network, ks=np.where(sliding, 0.0,
                                                       network.per_spring(network.ks)))
    return released if _holds(network, released) else full


def _holds(network: Network, stiffness: sp.csr_matrix) -> bool:
    """Whether the plates hold the cells against every rigid motion: the facets' springs
    take none of it, so its stiffness is the contacts' (rotation about the cells' centre,
    scaled by their extent so that the three motions compare)."""
    centroid = network.centroid[network.cells]
    arm = centroid - centroid.mean(axis=0)
    extent = max(float(np.abs(arm).max()), 1e-300)
    modes = np.zeros((network.n_cells, 3, 3))
    modes[:, 0, 0] = modes[:, 1, 1] = 1.0
    modes[:, 0, 2], modes[:, 1, 2], modes[:, 2, 2] = -arm[:, 1] / extent, arm[:, 0] / extent, \
        1.0 / extent
    modes = modes.reshape(-1, 3)
    dofs = free_dofs(network)
    rigid = modes.T @ (stiffness[dofs][:, dofs] @ modes)
    softest, stiffest = np.linalg.eigvalsh(0.5 * (rigid + rigid.T))[[0, -1]]
    return bool(softest > 0.0 and stiffest <= HELD_STIFFNESS_RATIO * softest)


def free_dofs(network: Network) -> np.ndarray:
    return (3 * np.flatnonzero(network.free)[:, None] + np.arange(3)).ravel()


def servo_dof(network: Network) -> int | None:
    """The DOF the servo plate moves along (biaxial's lateral plate), None without one."""
    if network.servo_body < 0:
        return None
    return 3 * network.servo_body + int(np.argmax(np.abs(network.servo_direction)))


@dataclass(frozen=True)
class TimeStep:
    dt: float              # time step used (s, or pseudo-time with mass scaling)
    stable_limit: float    # Gershgorin bound on the stable step for these masses
    mass: np.ndarray       # (n_bodies, 3) per-DOF masses used by the integrator
    mass_scaled: bool


class UnstableTimeStepError(ValueError):
    pass


def stable_time_step(network: Network, spec: SpecimenSpec,
                     stiffness: sp.csr_matrix | None = None,
                     damping: float | None = None) -> TimeStep:
    """Masses and time step for central differences.

    Stability of central differences needs dt < 2/ω_max; Gershgorin bounds ω_max² by
    max_i (1+α)·R_i/m_i, where R_i is the DOF's row sum |K|·1 over the free DOFs and the
    factor (1+α) covers local damping: in the highest mode the velocity changes sign every
    step, and the damping force α|f| then pushes with the spring force instead of against
    it (measured: without the factor the top modes grow into a limit cycle).

    With mass scaling (quasi-static runs), every DOF gets m_i = (1+α)·R_i/4, so the
    stable limit is 1 for all of them and tiny cells no longer dictate the step. Without
    it, real masses from the density give dt_limit = min_i 2·sqrt(m_i/((1+α)R_i)). The
    step is time_step_safety × the limit; a safety above 1 is refused (the bound is
    rigorous, so beyond it stability is not guaranteed). damping: the method's local
    damping α (default solver.damping, the explicit method's).
    """
    if stiffness is None:
        stiffness = assemble_stiffness(network)
    dofs = free_dofs(network)
    servo = servo_dof(network)
    if servo is not None:
        # the servo plate moves like a body: its DOF is in the bound (and in the rows of
        # the cells it touches); the kernel reads its mass from column 0
        dofs = np.append(dofs, servo)
    row_sum = np.asarray(abs(stiffness[dofs][:, dofs]).sum(axis=1)).ravel()
    alpha = spec.solver.damping if damping is None else damping
    row_sum = np.maximum(row_sum, np.finfo(float).tiny) * (1.0 + alpha)
    mass = np.full((network.n_bodies, 3), np.inf)
    if spec.solver.mass_scaling:
        mass.reshape(-1)[dofs] = row_sum / 4.0
        limit = 1.0
    else:
        cells = dofs if servo is None else dofs[:-1]
        real = network.real_mass.reshape(-1)[cells]
        mass.reshape(-1)[cells] = real
        limit = float(np.min(2.0 * np.sqrt(real / row_sum[: len(cells)])))
        if servo is not None:
            # the loading device has no real mass: the one stable at this step
            mass.reshape(-1)[servo] = row_sum[-1] * limit**2 / 4.0
    if servo is not None:
        mass[network.servo_body, 0] = mass.reshape(-1)[servo]
    safety = spec.solver.time_step_safety
    if safety > 1.0:
        raise UnstableTimeStepError(
            f"time step {safety:g} × the stable limit ({limit:.4g}) requested: central "
            "differences are only guaranteed stable up to the limit; use "
            "solver.time_step_safety ≤ 1")
    return TimeStep(dt=safety * limit, stable_limit=limit, mass=mass,
                    mass_scaled=spec.solver.mass_scaling)
