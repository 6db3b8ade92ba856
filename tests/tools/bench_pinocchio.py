"""Bench rows for the Pinocchio cross-check (issue 3), wired into `make bench` by tests/bench.py.

Side by side, in one run, on the same seeded configurations of the LEG:
- the helper's vectorised ``hu.jacobian(q)`` on 10^6 configurations in one call, per configuration;
- Pinocchio's foot Jacobian from a Python loop, per call, measured on the first 10^4 of them
  (a loop of 10^6 would take tens of seconds and says nothing more: the per-call cost is flat),
  two ways: ``computeFrameJacobian`` and ``computeJointJacobians`` + ``getFrameJacobian``.
Best of 3 repeats (min). Nothing here asserts a time. Run alone: `.venv/bin/python tests/tools/bench_pinocchio.py`.
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import hexleg_utils as hu  # noqa: E402
from bench import best  # noqa: E402
from notebook_definitions import definitions  # noqa: E402

N_HELPER = 10**6
N_PIN = 10**4


def rows():
    import pinocchio as pin

    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (N_HELPER, 3))
    hu.jacobian(q[:10])                                   # lambdify once, outside the timing
    t_hu = best(lambda: hu.jacobian(q)) / N_HELPER

    model, foot = hu.pinocchio_model()
    data = model.createData()
    qs = q[:N_PIN]

    def frame_jacobian():
        for qi in qs:
            pin.computeFrameJacobian(model, data, qi, foot, pin.LOCAL_WORLD_ALIGNED)

    def joint_jacobians():
        for qi in qs:
            pin.computeJointJacobians(model, data, qi)
            pin.getFrameJacobian(model, data, foot, pin.LOCAL_WORLD_ALIGNED)

    t_frame = best(frame_jacobian) / N_PIN
    t_joint = best(joint_jacobians) / N_PIN
    t_model = best(lambda: hu.pinocchio_model(), repeat=5)
    to_urdf = definitions("04-pinocchio-crosscheck")["to_urdf"]        # notebook 04's URDF writer
    t_urdf = best(lambda: pin.buildModelFromXML(to_urdf()), repeat=5)
    return [
        ("foot Jacobian, helper vs Pinocchio (same run; helper: one hu.jacobian() call on 10^6 configurations; "
         "Pinocchio: Python loop, per call, over 10^4 of them)",
         f"hu.jacobian {t_hu * 1e9:.0f} ns/config; pin.computeFrameJacobian {t_frame * 1e9:.0f} ns/call "
         f"({t_frame / t_hu:.0f}x the helper); pin.computeJointJacobians + getFrameJacobian "
         f"{t_joint * 1e9:.0f} ns/call ({t_joint / t_hu:.0f}x)"),
        ("hu.pinocchio_model() build / pin.buildModelFromXML(to_urdf()) (to_urdf: notebook 04)",
         f"{t_model * 1e3:.2f} ms / {t_urdf * 1e3:.2f} ms"),
    ]


if __name__ == "__main__":
    for label, text in rows():
        print(f"- {label}: {text}")
