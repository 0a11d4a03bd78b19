"""flexjoint's exception hierarchy and the mapping of the Rust errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from conftest import urdf_path

LINK = """
  <link name="{name}">
    <inertial>
      <origin xyz="0.1 0 0"/>
      <mass value="{mass}"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>"""

JOINT = """
  <joint name="{name}" type="{kind}">
    <parent link="{parent}"/>
    <child link="{child}"/>
    <origin xyz="0.2 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/>
  </joint>"""


def two_link_urdf(mass2: float = 1.0, kind2: str = "revolute", massless2: bool = False) -> str:
    link2 = '\n  <link name="l2"/>' if massless2 else LINK.format(name="l2", mass=mass2)
    return (
        '<robot name="test">\n  <link name="base"/>'
        + LINK.format(name="l1", mass=1.0)
        + link2
        + JOINT.format(name="j1", kind="revolute", parent="base", child="l1")
        + JOINT.format(name="j2", kind=kind2, parent="l1", child="l2")
        + "\n</robot>\n"
    )


def test_hierarchy() -> None:
    assert issubclass(fj.FlexError, RuntimeError)
    for cls in (fj.SingularError, fj.NoConvergenceError, fj.OutOfDomainError, fj.ModelError):
        assert issubclass(cls, fj.FlexError)
    assert issubclass(fj.ModelError, ValueError)
    assert not issubclass(fj.SingularError, ValueError)
    for exc in (fj.FlexError, fj.SingularError, fj.ModelError):
        assert exc.__module__ == "flexjoint"
        assert exc.__doc__


def test_valid_test_urdf() -> None:
    m = fj.Model.from_urdf_string(two_link_urdf())
    assert m.nv == 2 and m.joint_names == ["j1", "j2"] and m.name == "test"


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("<robot", "cannot parse URDF"),
        ("not xml at all", "cannot parse URDF"),
        ("", "cannot parse URDF"),
        (two_link_urdf(kind2="floating"), "unsupported type"),
        (two_link_urdf(kind2="planar"), "unsupported type"),
        (two_link_urdf(mass2=-1.0), "invalid inertia"),
        (two_link_urdf().replace('<child link="l2"/>', '<child link="nowhere"/>'), "nowhere"),
    ],
)
def test_bad_urdf_is_model_error(text: str, match: str) -> None:
    with pytest.raises(fj.ModelError, match=match) as info:
        fj.Model.from_urdf_string(text)
    # catchable both as a flexjoint error and as bad input
    assert isinstance(info.value, fj.FlexError)
    assert isinstance(info.value, ValueError)


def test_bad_urdf_file_is_model_error(tmp_path: Path) -> None:
    path = tmp_path / "bad.urdf"
    path.write_text("<robot name='x'><link name='a'/><joint")
    with pytest.raises(fj.ModelError, match="cannot parse URDF"):
        fj.Model.from_urdf(path)


def chain_urdf(n: int) -> str:
    """A serial chain of ``n`` revolute joints (``n + 1`` links), as in flex-dyn's tests/hostile.rs."""
    link = (
        '<link name="l{i}"><inertial><origin xyz="0 0 0.05"/><mass value="1"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>\n'
    )
    joint = (
        '<joint name="j{i}" type="revolute"><parent link="l{p}"/><child link="l{i}"/>'
        '<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>\n'
    )
    return (
        '<robot name="chain">\n'
        + "".join(link.format(i=i) for i in range(n + 1))
        + "".join(joint.format(i=i, p=i - 1) for i in range(1, n + 1))
        + "</robot>\n"
    )


def test_huge_urdf_is_model_error_not_an_abort() -> None:
    """A 200 000-link chain is refused (its nv × nv workspace would need 320 GB), quickly and
    without aborting the interpreter."""
    text = chain_urdf(200_000)
    with pytest.raises(fj.ModelError, match=r"nv = 200000") as info:
        fj.Model.from_urdf_string(text)
    assert "320000000000 bytes" in str(info.value)
    del text
    # The interpreter is alive and the library usable.
    m = fj.Model.from_urdf_string(chain_urdf(3))
    tau = m.rnea(np.zeros(3), np.zeros(3), np.zeros(3))
    assert tau.shape == (3,) and np.all(np.isfinite(tau))


def test_unknown_locked_joint() -> None:
    with pytest.raises(fj.ModelError, match="no_such_joint"):
        fj.Model.from_urdf(urdf_path("panda"), locked_joints=["no_such_joint"])


def test_missing_file(tmp_path: Path) -> None:
    missing = tmp_path / "missing.urdf"
    with pytest.raises(FileNotFoundError) as info:
        fj.Model.from_urdf(missing)
    assert isinstance(info.value, OSError)
    assert str(missing) in str(info.value)
    assert str(info.value).startswith("cannot read ")


def test_directory_is_os_error(tmp_path: Path) -> None:
    with pytest.raises(OSError):
        fj.Model.from_urdf(tmp_path)


def test_singular_mass_matrix() -> None:
    """A massless moving link gives a singular mass matrix: SingularError, not NaN."""
    m = fj.Model.from_urdf_string(two_link_urdf(massless2=True))
    q = np.array([0.1, 0.2])
    M = m.mass_matrix(q)  # computing M itself is fine
    assert np.all(M[1] == 0.0)
    with pytest.raises(fj.SingularError, match="mass matrix is singular") as info:
        m.forward_dynamics(q, [0.0, 0.0], [0.0, 0.0])
    assert isinstance(info.value, fj.FlexError) and isinstance(info.value, RuntimeError)
    with pytest.raises(fj.SingularError):
        m.cholesky(q)


def test_bad_sample_parameters() -> None:
    for kwargs in ({"m1": -1.0}, {"l2": 0.0}, {"m2": float("nan")}, {"l1": float("inf")}):
        with pytest.raises(fj.ModelError):
            fj.Model.two_link(**kwargs)
    with pytest.raises(fj.ModelError, match="maximum"):
        fj.Model.chain(10**6)
    with pytest.raises(OverflowError):
        fj.Model.chain(-1)
    with pytest.raises(fj.ModelError):
        fj.Model.single_link(mass=-1.0)
    with pytest.raises(fj.ModelError):
        fj.Model.single_link(inertia=float("nan"))


def test_bad_gravity() -> None:
    m = fj.Model.ur5()
    with pytest.raises(ValueError, match=r"^g: expected shape \(3,\), got \(2,\)$"):
        m.with_gravity([0.0, 1.0])
    with pytest.raises(ValueError, match="^g contains a non-finite value"):
        m.with_gravity([0.0, 0.0, float("nan")])


def test_unconvertible_arguments() -> None:
    m = fj.Model.ur5()
    z = np.zeros(6)
    with pytest.raises(ValueError, match="^q: cannot convert to a float64 array"):
        m.rnea(["a", "b", "c", "d", "e", "f"], z, z)
    with pytest.raises(TypeError, match="^v: cannot convert to a float64 array"):
        m.rnea(z, [object()] * 6, z)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        fj.Model.from_urdf(42)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        fj.Model.from_urdf_string(urdf_path("ur5").read_text(), locked_joints="shoulder_pan_joint")  # type: ignore[arg-type]
