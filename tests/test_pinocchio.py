"""The leg as a Pinocchio model and a URDF (hexleg_utils Pinocchio section; the URDF writer is notebook 04's
cells tagged "definitions", loaded here).

Pinocchio is the second, independent way to compute the kinematics: it composes SE(3)
placements in C++, the helper evaluates lambdified sympy products. Agreement for random
DH tables (any a >= 0, alpha in [-pi, pi], d) means the DH -> Pinocchio mapping is right.
"""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

import hexleg_utils as hu
from notebook_definitions import definitions


@pytest.fixture(scope="module")
def to_urdf():
    """Notebook 04's URDF writer, from its cells tagged "definitions" (a broken cell errors the tests that use it,
    not the whole run)."""
    return definitions("04-pinocchio-crosscheck", "to_urdf")["to_urdf"]


# Both sides are double-precision products of at most 4 rotations with lengths <= ~600 mm:
# rounding is ~1e-13 mm (seen: < 1e-12). 1e-9 mm leaves three orders of margin and is still a
# million times smaller than any modelling slip (a wrong d or a swapped alpha is >= mm-sized).
TOL_MM = 1e-9
TOL_ROT = 1e-12      # rotation entries (dimensionless), same reasoning
N_TABLES = 16        # each new table costs ~0.1-0.4 s of sympy lambdify in hu.fk / hu.jacobian
N_CONFIGS = 20


def random_table(rng, convention="standard"):
    """Signed lengths, joint offsets, either convention (a modified table ends in a random tool)."""
    n = int(rng.integers(1, 5))
    a = rng.uniform(-150, 150, n)
    d = rng.uniform(-100, 100, n)
    # some rows with a = 0 or d = 0 exactly: the special cases of the mapping
    a[rng.random(n) < 0.2] = 0.0
    d[rng.random(n) < 0.3] = 0.0
    d[a == 0] = np.where(d[a == 0] == 0, 40.0, d[a == 0])   # a = d = 0 has no solid (tested below)
    tool = (rng.uniform(-150, 150), rng.uniform(-math.pi, math.pi)) if convention == "modified" else (0, 0)
    if convention == "modified":
        d[0], a[0] = 0.0, 0.0                     # frame 0 on joint 1; a tube from o_1 to o_2 needs a1 or d2
        a[1:][a[1:] == 0] = 30.0
    return hu.DHTable(a=a, alpha=rng.uniform(-math.pi, math.pi, n), d=d, offset=rng.uniform(-math.pi, math.pi, n),
                      convention=convention, tool=tool)


def pin_chain(table):
    """An independent Pinocchio model of the DH chain, from the convention's elementary moves (no masses):
    the helper is not asked how to split A_i. Frames "frame0".."frame{n}" and "foot"."""
    def se3(R, p=(0, 0, 0)):
        return pin.SE3(R, np.array(p, float) * hu.MM_TO_M)
    rx, rz = (lambda t: pin.utils.rotate("x", t)), (lambda t: pin.utils.rotate("z", t))
    model, placement, frames = pin.Model(), pin.SE3.Identity(), [("frame0", 0, pin.SE3.Identity())]
    for i, (a, al, d, off) in enumerate(zip(table.a, table.alpha, table.d, table.offset)):
        if table.convention == "standard":   # A_i = Rz(q + off) Tz(d) Tx(a) Rx(al): joint at frame i-1
            before, after = se3(rz(off)), se3(np.eye(3), (0, 0, d)) * se3(np.eye(3), (a, 0, 0)) * se3(rx(al))
        else:                                # A_i = Rx(al) Tx(a) Rz(q + off) Tz(d): joint at frame i
            before, after = se3(rx(al)) * se3(np.eye(3), (a, 0, 0)) * se3(rz(off)) * se3(np.eye(3), (0, 0, d)), \
                pin.SE3.Identity()
        j = model.addJoint(i, pin.JointModelRZ(), placement * before, f"j{i + 1}")
        frames.append((f"frame{i + 1}", j, after))
        placement = after
    tool = se3(np.eye(3), (table.tool[0], 0, 0)) * se3(rx(table.tool[1]))
    frames.append(("foot", table.n, placement * tool))
    for name, j, M in frames:
        model.addFrame(pin.Frame(name, j, 0, M, pin.FrameType.OP_FRAME))
    return model


def pin_foot(model, data, foot, q):
    """(frames 0..n as 4x4 in mm, foot Jacobian LOCAL_WORLD_ALIGNED with J_v in mm/rad)."""
    n = model.nq
    J = pin.computeFrameJacobian(model, data, q, foot, pin.LOCAL_WORLD_ALIGNED).reshape(6, n)
    pin.updateFramePlacements(model, data)   # computeFrameJacobian ran forwardKinematics at q
    T = np.array([data.oMf[model.getFrameId(f"frame{i}")].homogeneous for i in range(n + 1)])
    T[:, :3, 3] /= hu.MM_TO_M
    J = J.copy()
    J[:3] /= hu.MM_TO_M
    return T, J


@pytest.fixture(scope="module")
def tables(rng_seed):
    rng = np.random.default_rng(rng_seed)
    return [hu.LEG] + [random_table(rng, ("standard", "modified")[k % 2]) for k in range(N_TABLES)]


def test_helper_and_an_independent_pinocchio_chain_agree_for_random_tables_of_both_conventions(tables, rng_seed):
    # the check: random tables, both conventions, offsets and signed lengths, against a Pinocchio model
    # built here from the convention's moves; TOL_MM: rounding of <= 5 products of lengths <= ~600 mm, ~1e-13 mm
    rng = np.random.default_rng(rng_seed + 7)
    assert {t.convention for t in tables} == {"standard", "modified"}
    for table in tables:
        model, ours = pin_chain(table), hu.pinocchio_model(table)
        data, data_ours, foot = model.createData(), ours[0].createData(), model.getFrameId("foot")
        for q in rng.uniform(-math.pi, math.pi, (N_CONFIGS, table.n)):
            J = pin.computeFrameJacobian(model, data, q, foot, pin.LOCAL_WORLD_ALIGNED).reshape(6, table.n).copy()
            pin.updateFramePlacements(model, data)
            pin.framesForwardKinematics(ours[0], data_ours, q)
            for M in (data.oMf[foot], data_ours.oMf[ours[1]]):
                np.testing.assert_allclose(M.translation / hu.MM_TO_M, hu.fk(q, table), rtol=0, atol=TOL_MM)
                np.testing.assert_allclose(M.rotation, hu.frames(q, table)[-1, :3, :3], rtol=0, atol=TOL_ROT)
            J[:3] /= hu.MM_TO_M
            np.testing.assert_allclose(J, hu.jacobian(q, table), rtol=0, atol=TOL_MM)


def test_pinocchio_model_matches_helper_frames_fk_and_jacobian_for_random_tables(tables, rng_seed):
    rng = np.random.default_rng(rng_seed + 1)
    for table in tables:
        model, foot = hu.pinocchio_model(table)
        data = model.createData()
        Q = rng.uniform(-math.pi, math.pi, (N_CONFIGS, table.n))
        T_hu, p_hu, J_hu = hu.frames(Q, table)[:, :table.n + 1], hu.fk(Q, table), hu.jacobian(Q, table)   # frames 0..n
        for k, q in enumerate(Q):
            T, J = pin_foot(model, data, foot, q)
            np.testing.assert_allclose(T[:, :3, :3], T_hu[k, :, :3, :3], rtol=0, atol=TOL_ROT, err_msg=str(table))
            np.testing.assert_allclose(T[:, :3, 3], T_hu[k, :, :3, 3], rtol=0, atol=TOL_MM, err_msg=str(table))
            np.testing.assert_allclose(data.oMf[foot].translation / hu.MM_TO_M, p_hu[k], rtol=0, atol=TOL_MM)
            np.testing.assert_allclose(J[:3], J_hu[k, :3], rtol=0, atol=TOL_MM, err_msg=str(table))
            np.testing.assert_allclose(J[3:], J_hu[k, 3:], rtol=0, atol=TOL_ROT, err_msg=str(table))


def test_foot_frame_is_dh_frame_n_and_named_foot():
    model, foot = hu.pinocchio_model()
    assert model.frames[foot].name == "foot"
    assert model.frames[foot].type == pin.FrameType.OP_FRAME
    assert model.getFrameId("foot") == foot
    data = model.createData()
    q = np.array([0.3, -0.4, 1.1])
    pin.framesForwardKinematics(model, data, q)
    np.testing.assert_allclose(data.oMf[foot].homogeneous, data.oMf[model.getFrameId("frame3")].homogeneous)
    np.testing.assert_allclose(data.oMf[foot].translation / hu.MM_TO_M, hu.fk(q), rtol=0, atol=TOL_MM)


def test_link_inertias_equal_outer_minus_inner_cylinder(tables):   # standard tables: the tube along (a, 0, d)
    tables = [t for t in tables if t.convention == "standard"]
    # second way: a tube is a solid cylinder minus its bore (pin.Inertia.FromCylinder, along z),
    # turned so that z runs along the tube and moved to its midpoint
    for table in tables:
        model, _ = hu.pinocchio_model(table)
        for i, solid in enumerate(hu.link_solids(table)):
            a, d = table.a[i] * hu.MM_TO_M, table.d[i] * hu.MM_TO_M
            length = math.hypot(a, d)
            r_out = solid.diameter_mm / 2 * hu.MM_TO_M
            r_in = r_out - solid.wall_mm * hu.MM_TO_M
            rho = solid.density_kg_m3
            tube = (pin.Inertia.FromCylinder(rho * math.pi * r_out ** 2 * length, r_out, length).matrix()
                    - pin.Inertia.FromCylinder(rho * math.pi * r_in ** 2 * length, r_in, length).matrix())
            placed = pin.SE3(pin.utils.rotate("y", math.atan2(a, d)), np.array([a, 0, d]) / 2)
            expected = placed.dualAction @ tube @ placed.actionInverse   # spatial inertia moved into the body frame
            scale = np.abs(expected).max()   # entries span 1e-6 (kg m^2) to 1e-2 (kg): compare on that scale
            np.testing.assert_allclose(model.inertias[i + 1].matrix(), expected, rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize("which", [0, 1, 2, 3, 4])   # the seed's leg, standard and modified tables
def test_urdf_round_trip_gives_same_kinematics_and_inertias(to_urdf, tables, which, rng_seed):
    table = tables[which]
    model, foot = hu.pinocchio_model(table)
    parsed = pin.buildModelFromXML(to_urdf(table))
    assert parsed.nq == model.nq == table.n
    assert [parsed.names[j] for j in range(parsed.njoints)] == [model.names[j] for j in range(model.njoints)]
    for j in range(1, model.njoints):
        assert parsed.joints[j].shortname() == "JointModelRZ"
        np.testing.assert_allclose(parsed.jointPlacements[j].homogeneous, model.jointPlacements[j].homogeneous,
                                   rtol=0, atol=1e-15)   # rpy -> matrix in the parser: one rounding
        np.testing.assert_allclose(parsed.inertias[j].matrix(), model.inertias[j].matrix(), rtol=1e-13, atol=1e-20)
    np.testing.assert_allclose(parsed.lowerPositionLimit, model.lowerPositionLimit)
    np.testing.assert_allclose(parsed.upperPositionLimit, model.upperPositionLimit)
    pfoot = parsed.getFrameId("foot")
    assert parsed.frames[pfoot].parentJoint == model.frames[foot].parentJoint == table.n
    d1, d2 = model.createData(), parsed.createData()
    for q in np.random.default_rng(rng_seed + which).uniform(-math.pi, math.pi, (20, table.n)):
        pin.framesForwardKinematics(model, d1, q)
        pin.framesForwardKinematics(parsed, d2, q)
        np.testing.assert_allclose(d2.oMf[pfoot].homogeneous, d1.oMf[foot].homogeneous, rtol=0, atol=1e-12)
        np.testing.assert_allclose(pin.computeGeneralizedGravity(parsed, d2, q),
                                   pin.computeGeneralizedGravity(model, d1, q), rtol=0, atol=1e-12)


def test_urdf_is_well_formed_xml_with_a_chain_ending_in_foot(to_urdf):
    root = ET.fromstring(to_urdf())
    assert root.tag == "robot" and root.get("name") == "hexleg"
    links = [el.get("name") for el in root.findall("link")]
    assert links == ["hip", "coxa", "femur", "tibia", "foot"]
    joints = root.findall("joint")
    assert [(j.get("name"), j.get("type")) for j in joints] == [
        ("joint1", "revolute"), ("joint2", "revolute"), ("joint3", "revolute"), ("foot_joint", "fixed")]
    chain = [(j.find("parent").get("link"), j.find("child").get("link")) for j in joints]
    assert chain == list(zip(links[:-1], links[1:]))
    for link in root.findall("link")[1:4]:
        inertia = link.find("inertial/inertia")
        assert float(link.find("inertial/mass").get("value")) > 0
        I = np.array([[float(inertia.get(f"i{r}{c}" if f"i{r}{c}" in inertia.attrib else f"i{c}{r}"))
                       for c in "xyz"] for r in "xyz"])
        assert np.all(np.linalg.eigvalsh(I) > 0)           # physically valid: positive definite
        colours = [tuple(float(x) for x in v.find("material/color").get("rgba").split()) for v in link.findall("visual")]
        assert colours[0] == tuple(float(x) for x in
                                   next(s for s in hu.LINK_SOLIDS if s.name == link.get("name")).rgba)


def test_bad_tables_get_clear_errors(to_urdf):
    with pytest.raises(ValueError, match=r"row 2 has a = d = 0.*has no length for its tube"):
        hu.pinocchio_model(hu.DHTable(a=(50, 0, 100), alpha=(0, 0, 0)))
    with pytest.raises(ValueError, match=r"row 1 has a = d = 0"):
        to_urdf(hu.DHTable(a=(0,), alpha=(0.5,)))
    with pytest.raises(ValueError, match=r"row 1 has a = d = 0"):
        to_urdf(hu.DHTable(a=(0, 10), alpha=(0, 0)))
    with pytest.raises(ValueError, match=r"table must be a DHTable .*got \(50, 100, 100\) \(tuple\)"):
        hu.pinocchio_model((50, 100, 100))
    with pytest.raises(ValueError, match="must be finite"):
        hu.pinocchio_model(hu.DHTable(a=(50, float("nan")), alpha=(0, 0)))
    with pytest.raises(ValueError, match=r"a_1 = d_2 = 0, so link .link1. has no length"):   # Craig: a_1, d_2
        to_urdf(hu.DHTable(a=(0, 0), alpha=(0, 0), d=(10, 0), convention="modified", tool=(50, 0)))
    with pytest.raises(TypeError, match=r"^to_urdf: table must be a DHTable .*got 3 \(int\)$"):
        to_urdf(3)                                 # its own check, naming the function the student called


def test_zero_a_with_offset_d_is_a_valid_link():
    # a = 0 with d != 0 is a real link (a tube along z_{i-1}): it must build and agree with hu.fk
    table = hu.DHTable(a=(0.0, 100.0), alpha=(math.pi / 2, 0.0), d=(60.0, 0.0))
    model, foot = hu.pinocchio_model(table)
    data = model.createData()
    q = np.array([0.7, -0.2])
    pin.framesForwardKinematics(model, data, q)
    np.testing.assert_allclose(data.oMf[foot].translation / hu.MM_TO_M, hu.fk(q, table), rtol=0, atol=TOL_MM)
    # the tube runs from o_0 up z_0 to o_1: its centre of mass is halfway, at d1 / 2, in m
    np.testing.assert_allclose(model.inertias[1].lever, [0, 0, table.d[0] / 2 * hu.MM_TO_M], rtol=0, atol=1e-15)
