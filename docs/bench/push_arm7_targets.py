"""How often random joint targets put push-arm7's tool over the table in front of the arm: over
the target box of assets/envs/push-arm7.toml and over the joints' whole ranges (the URDF's
limits). Forward kinematics of assets/urdf/arm7_push.urdf (every joint origin a z offset, axes
z, y, z, -y, z, y, z; the tool 4.5 cm past a7). Run: python3 docs/bench/push_arm7_targets.py"""
import numpy as np


def rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def ry(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


OFFSETS = [0.1575, 0.2025, 0.2045, 0.2155, 0.1845, 0.2155, 0.081]
AXES = [rz, ry, rz, lambda t: ry(-t), rz, ry, rz]


def tool(q):
    r, p = np.eye(3), np.zeros(3)
    for o, axis, t in zip(OFFSETS, AXES, q):
        p = p + r @ np.array([0, 0, o])
        r = r @ axis(t)
    return p + r @ np.array([0, 0, 0.045])


def over_table(lo, hi, n=100_000, seed=0):
    q = np.random.default_rng(seed).uniform(lo, hi, (n, 7))
    p = np.array([tool(x) for x in q])
    inside = (p[:, 2] > 0.0) & (p[:, 2] < 0.1) & (p[:, 0] > 0.4) & (p[:, 0] < 0.85) & (abs(p[:, 1]) < 0.35)
    return inside.mean()


home = [0, 0.885, 0, -1.9389, 0, 0.3177, 0]
print("tool at home:", tool(home))
box = ([-0.7, 0.4, -0.5, -2.09, -0.5, -0.4, -0.3], [0.7, 1.8, 0.5, -0.4, 0.5, 1.5, 0.3])
limits = ([-2.96706, -2.094395, -2.96706, -2.094395, -2.96706, -2.094395, -3.054326],
          [2.96706, 2.094395, 2.96706, 2.094395, 2.96706, 2.094395, 3.054326])
print("tool 0-10 cm above the table, x in (0.4, 0.85), |y| < 0.35, of 100,000 random targets:")
print(f"  in the target box:     {100 * over_table(*box):.2f}%")
print(f"  over the joint ranges: {100 * over_table(*limits):.2f}%")
span = np.subtract(box[1], box[0]) / np.subtract(limits[1], limits[0])
print("the box's width as a fraction of each joint's range:", np.round(span, 3))
