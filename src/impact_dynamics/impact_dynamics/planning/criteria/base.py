"""What a planner criterion is: a small object with its value and its analytic gradient on a
batch of configurations (one module per criterion in this package, as pink's tasks are).

A criterion f of the contact point's configurations θ is judged in its ``sense`` (+1: larger
is better, −1: smaller) for the impact's h1 (eq. 18), K_e [N/m] and v₀ [m/s]. The searched
planner climbs it with its gradient ∂f/∂θ, which every criterion writes as a sum of the two
kinds of bilinear terms of :mod:`..task_gradient` (eᵀ ∂J x and pᵀ ∂H r), collected in
:class:`GradientTerms`. A criterion that the sampled model of the controller as it runs ranks
better than any closed form (``sampled``: the peak penetration) is also screened on another
criterion (``screened_on``), its optima ranked again and refined on the sampled model, and its
reported value is that model's.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ...conditions import ImpactConditions
from ...measures.task_batch import TaskBatch


@dataclass
class GradientTerms:
    """The terms of ∂f/∂θ = Σ eᵀ ∂J x − Σ pᵀ ∂H r (:func:`..task_gradient.criterion_gradient`)
    of the configurations of ``task`` (arrays along the batch's last axis).

    Attributes:
        task: the task matrices of the batch; u: the impact direction broadcast to its shape.
        e, x, p, r: the terms' vectors, in the order they are summed.
    """

    task: TaskBatch
    u: np.ndarray
    e: list[np.ndarray] = field(default_factory=list)
    x: list[np.ndarray] = field(default_factory=list)
    p: list[np.ndarray] = field(default_factory=list)
    r: list[np.ndarray] = field(default_factory=list)

    def add_inverse_mass(self, weight: np.ndarray | float) -> None:
        """weight × ∂(uᵀ M⁻¹ u) = weight × (2 uᵀ ∂J b − bᵀ ∂H b) (b = H⁻¹ Jᵀ u)."""
        b = self.task.b
        self.e.append(2.0 * weight * self.u)
        self.x.append(b)
        self.p.append(weight * b)
        self.r.append(b)

    def add_joint_rate(self, joint: np.ndarray, weight: np.ndarray) -> None:
        """weight × ∂w_i of the net-only approach rate w = J_H⁺ u of joint i = ``joint`` (one
        per configuration): (M u)ᵀ ∂J β − gᵀ ∂J w − βᵀ ∂H w with a = H⁻¹ e_i, g = M J a,
        β = a − B g (B = H⁻¹ Jᵀ)."""
        task = self.task
        a = task.H_inv[:, joint, np.arange(joint.size)]
        g = np.einsum("abn,bn->an", task.M, np.einsum("ain,in->an", task.J, a))
        beta = a - np.einsum("ian,an->in", task.B, g)
        self.e += [weight * task.Mu, -weight * g]
        self.x += [beta, task.w]
        self.p += [weight * beta]
        self.r += [task.w]

    def add_damping(self, scale: np.ndarray | float) -> None:
        """scale × ∂(a_x / h1): uᵀ ∂J α + (M u)ᵀ ∂J β' − γᵀ ∂J w − αᵀ ∂H b − β'ᵀ ∂H w with
        α = H⁻¹ K_D w, β = H⁻¹ K_D b, γ = M J β, β' = β − B γ (w = J_H⁺ u)."""
        task = self.task
        b, w, Mu = task.b, task.w, task.Mu
        kd = task.kd[:, None]
        alpha = np.einsum("ijn,jn->in", task.H_inv, kd * w)
        beta = np.einsum("ijn,jn->in", task.H_inv, kd * b)
        gamma = np.einsum("abn,bn->an", task.M, np.einsum("ain,in->an", task.J, beta))
        beta2 = beta - np.einsum("ian,an->in", task.B, gamma)
        self.e += [scale * self.u, scale * Mu, -scale * gamma]
        self.x += [alpha, beta2, w]
        self.p += [scale * alpha, scale * beta2]
        self.r += [b, w]


class Criterion(ABC):
    """A planner criterion (see the module). Subclasses set the class attributes and the two
    methods; instances carry no state."""

    #: the request's name of the criterion (``PlanImpact.Request.criterion``)
    name: ClassVar[str]
    #: +1 when larger is better, −1 when smaller is better
    sense: ClassVar[int]
    #: the value's unit, for messages
    unit: ClassVar[str]
    #: the searched planner climbs this criterion first, then this one (None: itself)
    screened_on: ClassVar[str | None] = None
    #: ranked, refined and reported by the sampled model of the controller as it runs
    sampled: ClassVar[bool] = False
    #: the criterion is a speed for a force limit: the request must give one
    needs_force_limit: ClassVar[bool] = False
    #: the index the planner ranks candidates by (None: this criterion's own value); a
    #: criterion that the sampled model's peak ranks names ``peak_penetration``
    ranked_by: ClassVar[str | None] = None

    @property
    def ranking(self) -> str:
        """The name of the index candidates are ranked by (:attr:`ranked_by` or the name)."""
        return self.ranked_by or self.name

    def bind(self, conditions: ImpactConditions) -> Criterion:
        """This criterion for an impact's conditions (one that needs more than h1, K_e and v₀,
        such as a force limit, returns an instance that carries it; the others themselves)."""
        return self

    @abstractmethod
    def value(self, task: TaskBatch, h1: float, wall_stiffness: float, v0: float) -> np.ndarray:
        """The criterion of each configuration of ``task`` (N), for h1, K_e [N/m], v₀ [m/s]."""

    @abstractmethod
    def gradient(self, terms: GradientTerms, h1: float, wall_stiffness: float, v0: float) -> None:
        """Add ∂f/∂θ's terms to ``terms`` (same h1, K_e, v₀ as :meth:`value`)."""
