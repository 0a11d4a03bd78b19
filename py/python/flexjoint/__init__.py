"""flexjoint: real-time control of robots with elastic and variable-stiffness joints.

The compiled core lives in the private module ``flexjoint._flexjoint``; this package
re-exports its public names explicitly (see ``__all__``).

>>> import flexjoint as fj
>>> m = fj.Model.ur5()
>>> m.rnea([0.0] * 6, [0.0] * 6, [0.0] * 6).shape
(6,)
"""

from ._flexjoint import (
    FlexError,
    Model,
    ModelError,
    NoConvergenceError,
    OutOfDomainError,
    SingularError,
    __version__,
)

__all__ = [
    # dynamics
    "Model",
    # errors
    "FlexError",
    "ModelError",
    "NoConvergenceError",
    "OutOfDomainError",
    "SingularError",
    # metadata
    "__version__",
]
