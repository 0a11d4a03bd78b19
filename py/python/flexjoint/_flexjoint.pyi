"""Type stubs of the compiled module ``flexjoint._flexjoint`` (import from ``flexjoint``).

Conventions (DESIGN §6): every array argument accepts anything NumPy converts to float64
(ndarray of any real dtype, list, tuple); a wrong shape or a NaN/inf raises ``ValueError``
naming the argument, e.g. ``q: expected shape (6,), got (5,)``. Every result is a new
float64 ``ndarray`` of shape ``(nv,)`` or ``(nv, nv)``. Units are those of the model (SI for
URDF robots, N·mm for ``Model.single_link``).
"""

from os import PathLike
from typing import TypeAlias, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "__version__",
    "FlexError",
    "SingularError",
    "NoConvergenceError",
    "OutOfDomainError",
    "ModelError",
    "Model",
]

__version__: str

_Vector: TypeAlias = npt.NDArray[np.float64]
"""A float64 array of shape (n,)."""
_Matrix: TypeAlias = npt.NDArray[np.float64]
"""A float64 array of shape (rows, cols), C order."""

# ----- errors -------------------------------------------------------------------------------

class FlexError(RuntimeError):
    """Base class of flexjoint's own errors (a numerical failure or a model that cannot be built)."""

class SingularError(FlexError):
    """A matrix that must be inverted (e.g. the mass matrix) is singular or not positive definite."""

class NoConvergenceError(FlexError):
    """An iterative solver (e.g. Newton's method) did not converge within its iteration bound."""

class OutOfDomainError(FlexError):
    """A function (e.g. a transmission characteristic) was evaluated outside its domain."""

class ModelError(FlexError, ValueError):
    """A robot model cannot be built: malformed URDF, invalid kinematic tree, non-physical
    inertia, unsupported joint type or invalid model parameter. Derives from both FlexError
    and ValueError."""

# ----- dynamics -----------------------------------------------------------------------------

@final
class Model:
    """A rigid-body robot model (immutable) with its own workspace.

    Build one with ``Model.from_urdf(path)``, ``Model.from_urdf_string(text)`` or a sample
    (``Model.ur5()``, ``Model.panda()``, ``Model.single_link()``, ...). Joint order is
    Pinocchio's (depth-first from the root link). Safe to share between threads.
    """

    # construction

    @staticmethod
    def from_urdf(
        path: str | PathLike[str], locked_joints: list[str] | None = None
    ) -> Model:
        """Load a URDF file (SI units, gravity (0, 0, -9.81)).

        Joints named in ``locked_joints`` are treated as fixed at position 0 (e.g. to drop a
        gripper). Raises ``FileNotFoundError``/``OSError`` if the file cannot be read and
        ``ModelError`` if it is not a valid model (malformed XML, no single root, unsupported
        joint type, invalid inertia, unknown locked joint).
        """

    @staticmethod
    def from_urdf_string(text: str, locked_joints: list[str] | None = None) -> Model:
        """Build a model from URDF text (see ``from_urdf``); raises ``ModelError``."""

    @staticmethod
    def single_link(
        inertia: float = 8.333,
        mass: float = 0.1,
        com_distance: float = 250.0,
        g0: float = 9810.0,
    ) -> Model:
        """The single link of Sect. 2.1 of the paper, in N·mm units.

        ``inertia`` M [N·mm·s²/rad], ``mass`` m [kg], ``com_distance`` d [mm], ``g0`` [mm/s²];
        g(q) = m d g0 sin q (245.25 N·mm with the defaults), q = 0 hanging down. Torques are
        in N·mm.
        """

    @staticmethod
    def two_link(
        l1: float = 0.5, l2: float = 0.5, m1: float = 1.0, m2: float = 1.0
    ) -> Model:
        """A planar two-link arm in the vertical x-y plane (gravity (0, -9.81, 0)), SI.

        Both joints about z, uniform rods of lengths ``l1``, ``l2`` [m] and masses ``m1``,
        ``m2`` [kg] (all finite and > 0, else ``ModelError``). At q = 0 the arm points along +x.
        """

    @staticmethod
    def chain(n: int) -> Model:
        """An ``n``-link spatial serial chain (SI), e.g. ``Model.chain(24)``.

        Revolute joints about z, y, x in turn, 0.3 m links of 1 kg. ``n`` ≤ 4096.
        """

    @staticmethod
    def ur5() -> Model:
        """The UR5 arm (6 revolute joints) from the bundled URDF."""

    @staticmethod
    def panda() -> Model:
        """The Franka Panda as in its URDF: 7 arm joints + 2 finger joints (nv = 9)."""

    @staticmethod
    def panda_arm() -> Model:
        """The 7-DoF Panda arm (both finger joints locked at 0)."""

    @staticmethod
    def baxter() -> Model:
        """Baxter (nv = 19: head pan, two 7-DoF arms, two 2-finger grippers)."""

    def with_gravity(self, g: npt.ArrayLike) -> Model:
        """The same model with another gravity vector ``g`` (3,) in the root frame."""

    def __copy__(self) -> Model:
        """The model itself (a ``Model`` is immutable)."""

    def __deepcopy__(self, memo: object, /) -> Model:
        """The model itself (a ``Model`` is immutable)."""

    # properties

    @property
    def nv(self) -> int:
        """Number of velocity (= position) coordinates."""

    @property
    def name(self) -> str:
        """The model's name (the URDF robot name)."""

    @property
    def joint_names(self) -> list[str]:
        """Names of the moving joints in coordinate order (Pinocchio's order)."""

    @property
    def frame_names(self) -> list[str]:
        """Names of the frames (one per URDF link), the keys of ``forward_kinematics``."""

    @property
    def gravity_vector(self) -> _Vector:
        """Gravity acceleration (3,) in the root frame (change it with ``with_gravity``)."""

    @property
    def lower_limits(self) -> _Vector:
        """Lower position limits (nv,) (-inf where the model gives none)."""

    @property
    def upper_limits(self) -> _Vector:
        """Upper position limits (nv,) (+inf where the model gives none)."""

    @property
    def velocity_limits(self) -> _Vector:
        """Velocity limits (nv,) (+inf where the model gives none)."""

    @property
    def effort_limits(self) -> _Vector:
        """Effort limits (nv,) (+inf where the model gives none)."""

    @property
    def total_mass(self) -> float:
        """Total mass of the moving bodies."""

    # algorithms

    def rnea(self, q: npt.ArrayLike, v: npt.ArrayLike, a: npt.ArrayLike) -> _Vector:
        """Inverse dynamics tau = M(q) a + c(q, v) + g(q) (RNEA), shape (nv,)."""

    def rnea_derivatives(
        self,
        q: npt.ArrayLike,
        v: npt.ArrayLike,
        a: npt.ArrayLike,
        jerk: npt.ArrayLike,
        snap: npt.ArrayLike,
        gravity: bool = True,
    ) -> tuple[_Vector, _Vector, _Vector]:
        """``(tau, dtau, ddtau)``: tau and its first and second time derivatives.

        Along a motion with derivatives (q, q', q'', q''', q'''') = (q, v, a, jerk, snap), in
        one O(n) pass (high-order RNEA); ddtau = M snap + 2 dM/dt jerk + d²M/dt² a + c'' + g''.
        ``gravity=False`` leaves gravity out (tau - g and its derivatives).
        """

    def rnea_first_derivative(
        self, q: npt.ArrayLike, v: npt.ArrayLike, a: npt.ArrayLike, jerk: npt.ArrayLike
    ) -> tuple[_Vector, _Vector]:
        """``(tau, dtau)``: tau and its first time derivative along (q, v, a, jerk)."""

    def gravity(self, q: npt.ArrayLike) -> _Vector:
        """Generalized gravity g(q), shape (nv,)."""

    def gravity_derivatives(
        self, q: npt.ArrayLike, v: npt.ArrayLike, a: npt.ArrayLike
    ) -> tuple[_Vector, _Vector, _Vector]:
        """``(g, dg, ddg)`` along a motion through (q, v, a).

        dg = dg/dq v, ddg = dg/dq a + vᵀ d²g/dq² v, in O(n).
        """

    def gravity_jacobian(self, q: npt.ArrayLike) -> _Matrix:
        """The gravity Jacobian dg/dq, shape (nv, nv)."""

    def mass_matrix(self, q: npt.ArrayLike) -> _Matrix:
        """The joint-space mass matrix M(q), shape (nv, nv), symmetric (CRBA)."""

    def cholesky(self, q: npt.ArrayLike) -> _Matrix:
        """The lower Cholesky factor L of the mass matrix, M(q) = L Lᵀ, shape (nv, nv).

        Raises ``SingularError`` if M(q) is not positive definite (e.g. a massless moving link).
        """

    def nonlinear_effects(self, q: npt.ArrayLike, v: npt.ArrayLike) -> _Vector:
        """Nonlinear effects c(q, v) + g(q), shape (nv,)."""

    def coriolis(self, q: npt.ArrayLike, v: npt.ArrayLike) -> _Vector:
        """Coriolis and centrifugal torques c(q, v) (no gravity), shape (nv,)."""

    def forward_dynamics(
        self, q: npt.ArrayLike, v: npt.ArrayLike, tau: npt.ArrayLike
    ) -> _Vector:
        """Forward dynamics a = M(q)⁻¹ (tau - c(q, v) - g(q)), shape (nv,).

        Raises ``SingularError`` if M(q) is not positive definite.
        """

    def forward_kinematics(self, q: npt.ArrayLike) -> dict[str, _Matrix]:
        """World placement of every frame as a 4x4 homogeneous transform, keyed by frame name.

        The transform maps frame coordinates to world (root link) coordinates; the frame of a
        link moved by a joint is that joint's frame.
        """
