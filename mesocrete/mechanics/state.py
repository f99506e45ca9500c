"""The mutable state of a run, shared by both solution methods, and what one increment
of either method reports."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .kernel_state import Energy, History, Motion, Response
from .kernels import column_sums, stored_energies
from .laws import MECHANISMS
from .network import Network


class SolverError(RuntimeError):
    """The run cannot give a trustworthy result; the message says why."""


@dataclass
class IncrementOutcome:
    """What a method reports for one load increment.

    advanced: the state moved to the increment's end (the explicit method always moves,
    converged or not; the implicit one only when it converged)."""

    converged: bool
    advanced: bool
    iterations: int          # relaxation steps (explicit) or Newton iterations (implicit)
    evaluations: int         # passes over all springs
    residual_ratio: float
    linear_iterations: int = 0
    factorizations: int = 0
    #: implicit, not converged: the iterate with the smallest out-of-balance norm (all
    #: bodies, plates at the increment's end) and the plate reaction there
    best_displacement: np.ndarray | None = None
    best_reaction: float = 0.0
    best_ratio: float = float("inf")


@dataclass
class SolverState:
    """All mutable arrays of a run (struct of arrays, allocated once)."""

    displacement: np.ndarray
    velocity: np.ndarray
    body_force: np.ndarray
    opening: np.ndarray
    plastic_n: np.ndarray
    plastic_s: np.ndarray
    slip_total: np.ndarray         # (n_springs,) accumulated plastic slip (laws.py)
    failed: np.ndarray
    force_n: np.ndarray
    force_s: np.ndarray
    delta_n: np.ndarray
    delta_s: np.ndarray
    edge_force: np.ndarray
    spring_work: np.ndarray
    dissipation: np.ndarray        # (n_springs, 5) by mechanism, columns laws.MECHANISMS
    residual_sq: np.ndarray
    damping_work: np.ndarray
    kinetic: np.ndarray
    algorithmic_work: np.ndarray   # (n_springs,) what the implicit method dissipates
    external_work: np.ndarray = field(default_factory=lambda: np.zeros(1))

    @classmethod
    def zeros(cls, network: Network) -> "SolverState":
        nb, ns, ne = network.n_bodies, network.n_springs, network.n_edges
        return cls(
            displacement=np.zeros((nb, 3)), velocity=np.zeros((nb, 3)),
            body_force=np.zeros((nb, 3)), opening=np.zeros(ns), plastic_n=np.zeros(ns),
            plastic_s=np.zeros(ns), slip_total=np.zeros(ns), failed=np.zeros(ns, np.int8),
            force_n=np.zeros(ns),
            force_s=np.zeros(ns), delta_n=np.zeros(ns), delta_s=np.zeros(ns),
            edge_force=np.zeros((ne, 4)), spring_work=np.zeros(ns),
            dissipation=np.zeros((ns, len(MECHANISMS))),
            residual_sq=np.zeros(nb), damping_work=np.zeros(nb), kinetic=np.zeros(nb),
            algorithmic_work=np.zeros(ns))

    # --- the kernels' named inputs (kernel_state), views of the arrays above ----------
    @property
    def history(self) -> History:
        return History(self.opening, self.plastic_n, self.plastic_s, self.slip_total,
                       self.failed)

    @property
    def response(self) -> Response:
        return Response(self.force_n, self.force_s, self.delta_n, self.delta_s,
                        self.edge_force)

    @property
    def motion(self) -> Motion:
        return Motion(self.displacement, self.velocity, self.body_force, self.residual_sq)

    @property
    def energy(self) -> Energy:
        return Energy(self.spring_work, self.dissipation, self.damping_work, self.kinetic,
                      self.external_work)

    # --- energies (N·mm) ----------------------------------------------------------------
    def stored_energy(self, network: Network) -> float:
        """The springs' elastic energy (laws.stored_energy), summed in index order."""
        per_spring = np.empty(network.n_springs)
        stored_energies(network.springs, self.history, self.response, per_spring)
        return float(np.sum(per_spring))

    def energies(self, network: Network) -> dict[str, float]:
        stored = self.stored_energy(network)
        work = float(np.sum(self.spring_work))
        return {
            "external_work": float(self.external_work[0]),
            "elastic_energy": stored,
            "dissipated_energy": work - stored,
            "kinetic_energy": float(np.sum(self.kinetic)),
            # numerical dissipation: local damping (explicit), the difference between the
            # trapezoidal and the path work of the springs (implicit)
            "damping_energy": float(np.sum(self.damping_work) + np.sum(self.algorithmic_work)),
            # the dissipated energy by mechanism (laws.py); their sum is dissipated_energy
            # up to the O(Δ²) difference of the trapezoidal work and the return mapping
            **{f"dissipated_{name}": float(total) for name, total in
               zip(MECHANISMS, column_sums(self.dissipation))},
        }
