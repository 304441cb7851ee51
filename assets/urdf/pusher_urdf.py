"""Writes pusher.urdf: the arm, object and goal of Gymnasium's Pusher-v5 (pusher_v5.xml), from the
published geometry, with every body's mass, centre of mass and inertia computed from its geoms as
MuJoCo's `inertiafromgeom` computes them (uniform density: 300 for the arm, 0.01 for the object's
cylinder, 1e-5 for the goal's).

Run from the repository root: python3 assets/urdf/pusher_urdf.py > assets/urdf/pusher.urdf
crates/python/tests/test_pusher_model.py checks the result against MuJoCo's own compiled model.
"""
import math

ARM_DENSITY = 300.0

# (name, parent, pos in parent, joint or None, geoms, collides)
# joint: (name, kind, axis, lower, upper, damping)
# geom: ("sphere", r, centre) | ("capsule", r, p0, p1) | ("cylinder", r, half_height, centre)
BODIES = [
    ("r_shoulder_pan_link", "world", (0, -0.6, 0),
     ("r_shoulder_pan_joint", "revolute", (0, 0, 1), -2.2854, 1.714602, 1.0),
     [("sphere", 0.05, (-0.06, 0.05, 0.2)), ("sphere", 0.05, (0.06, 0.05, 0.2)),
      ("sphere", 0.03, (-0.06, 0.09, 0.2)), ("sphere", 0.03, (0.06, 0.09, 0.2)),
      ("capsule", 0.1, (0, 0, -0.4), (0, 0, 0.2))], False, ARM_DENSITY),
    ("r_shoulder_lift_link", "r_shoulder_pan_link", (0.1, 0, 0),
     ("r_shoulder_lift_joint", "revolute", (0, 1, 0), -0.5236, 1.3963, 1.0),
     [("capsule", 0.1, (0, -0.1, 0), (0, 0.1, 0))], False, ARM_DENSITY),
    ("r_upper_arm_roll_link", "r_shoulder_lift_link", (0, 0, 0),
     ("r_upper_arm_roll_joint", "revolute", (1, 0, 0), -1.5, 1.7, 0.1),
     [("capsule", 0.02, (-0.1, 0, 0), (0.1, 0, 0))], False, ARM_DENSITY),
    ("r_upper_arm_link", "r_upper_arm_roll_link", (0, 0, 0), None,
     [("capsule", 0.06, (0, 0, 0), (0.4, 0, 0))], False, ARM_DENSITY),
    ("r_elbow_flex_link", "r_upper_arm_link", (0.4, 0, 0),
     ("r_elbow_flex_joint", "revolute", (0, 1, 0), -2.3213, 0.0, 0.1),
     [("capsule", 0.06, (0, -0.02, 0), (0, 0.02, 0))], False, ARM_DENSITY),
    ("r_forearm_roll_link", "r_elbow_flex_link", (0, 0, 0),
     ("r_forearm_roll_joint", "revolute", (1, 0, 0), -1.5, 1.5, 0.1),
     [("capsule", 0.02, (-0.1, 0, 0), (0.1, 0, 0))], False, ARM_DENSITY),
    ("r_forearm_link", "r_forearm_roll_link", (0, 0, 0), None,
     [("capsule", 0.05, (0, 0, 0), (0.291, 0, 0))], False, ARM_DENSITY),
    ("r_wrist_flex_link", "r_forearm_link", (0.321, 0, 0),
     ("r_wrist_flex_joint", "revolute", (0, 1, 0), -1.094, 0.0, 0.1),
     [("capsule", 0.01, (0, -0.02, 0), (0, 0.02, 0))], False, ARM_DENSITY),
    ("r_wrist_roll_link", "r_wrist_flex_link", (0, 0, 0),
     ("r_wrist_roll_joint", "revolute", (1, 0, 0), -1.5, 1.5, 0.1),
     [("capsule", 0.02, (0, -0.1, 0), (0, 0.1, 0)), ("capsule", 0.02, (0, -0.1, 0), (0.1, -0.1, 0)),
      ("capsule", 0.02, (0, 0.1, 0), (0.1, 0.1, 0))], True, ARM_DENSITY),
    ("tips_arm", "r_wrist_roll_link", (0, 0, 0), None,
     [("sphere", 0.01, (0.1, -0.1, 0)), ("sphere", 0.01, (0.1, 0.1, 0))], False, ARM_DENSITY),
    # The object: one body on two slides (y, then x, MuJoCo's order), as two links.
    ("object_slide_y", "world", (0.45, -0.05, -0.275),
     ("obj_slidey", "prismatic", (0, 1, 0), -10.3213, 10.3, 0.5), [], False, 0.0),
    ("object", "object_slide_y", (0, 0, 0),
     ("obj_slidex", "prismatic", (1, 0, 0), -10.3213, 10.3, 0.5),
     [("cylinder", 0.05, 0.05, (0, 0, 0))], True, 0.01),
    ("goal_slide_y", "world", (0.45, -0.05, -0.323),
     ("goal_slidey", "prismatic", (0, 1, 0), -10.3213, 10.3, 0.5), [], False, 0.0),
    ("goal", "goal_slide_y", (0, 0, 0),
     ("goal_slidex", "prismatic", (1, 0, 0), -10.3213, 10.3, 0.5),
     [("cylinder", 0.08, 0.001, (0, 0, 0))], False, 1e-5),
]


def sub(a, b):
    return [x - y for x, y in zip(a, b)]


def outer_inertia(m, d):
    """Parallel-axis term m (|d|^2 I - d d^T)."""
    dd = sum(x * x for x in d)
    return [[m * ((dd if i == j else 0.0) - d[i] * d[j]) for j in range(3)] for i in range(3)]


def rotated(diag, axis):
    """The inertia tensor with principal moments `diag` = (transverse, transverse, axial) about a
    symmetry axis along the unit vector `axis`: I = It 1 + (Ia - It) a a^T."""
    it, _, ia = diag
    return [[(it if i == j else 0.0) + (ia - it) * axis[i] * axis[j] for j in range(3)] for i in range(3)]


def geom_mass_inertia(g, density):
    """Mass, centre and inertia tensor about the centre, as MuJoCo computes them for a geom."""
    pi = math.pi
    if g[0] == "sphere":
        _, r, c = g
        m = density * 4.0 / 3.0 * pi * r ** 3
        i = 2.0 / 5.0 * m * r * r
        return m, list(c), [[i if a == b else 0.0 for b in range(3)] for a in range(3)]
    if g[0] == "capsule":
        _, r, p0, p1 = g
        axis = sub(p1, p0)
        height = math.sqrt(sum(x * x for x in axis))
        axis = [x / height for x in axis]
        centre = [(a + b) / 2.0 for a, b in zip(p0, p1)]
        sphere_mass = density * 4.0 / 3.0 * pi * r ** 3
        cylinder_mass = density * pi * r * r * height
        m = sphere_mass + cylinder_mass
        it = cylinder_mass * (3 * r * r + height * height) / 12.0 + sphere_mass * (
            2 * r * r / 5.0 + height * height / 4.0 + 3 * height * r / 8.0)
        ia = cylinder_mass * r * r / 2.0 + sphere_mass * 2 * r * r / 5.0
        return m, centre, rotated((it, it, ia), axis)
    _, r, hh, c = g
    height = 2.0 * hh
    m = density * pi * r * r * height
    it = m * (3 * r * r + height * height) / 12.0
    ia = m * r * r / 2.0
    return m, list(c), rotated((it, it, ia), (0, 0, 1))


def body_inertial(geoms, density):
    parts = [geom_mass_inertia(g, density) for g in geoms]
    mass = sum(p[0] for p in parts)
    if mass == 0.0:
        return 0.0, [0.0, 0.0, 0.0], [[0.0] * 3 for _ in range(3)]
    com = [sum(p[0] * p[1][k] for p in parts) / mass for k in range(3)]
    tensor = [[0.0] * 3 for _ in range(3)]
    for m, c, inertia in parts:
        shift = outer_inertia(m, sub(c, com))
        for i in range(3):
            for j in range(3):
                tensor[i][j] += inertia[i][j] + shift[i][j]
    return mass, com, tensor


def f(x):
    return repr(float(x))


def capsule_collision(r, p0, p1):
    """A URDF capsule along z, placed and turned to run from p0 to p1."""
    axis = sub(p1, p0)
    length = math.sqrt(sum(x * x for x in axis))
    centre = [(a + b) / 2.0 for a, b in zip(p0, p1)]
    ux, uy, uz = [x / length for x in axis]
    # rpy turning z onto the axis: pitch about y, then yaw about z.
    pitch = math.atan2(math.hypot(ux, uy), uz)
    yaw = math.atan2(uy, ux)
    return (f"      <origin xyz=\"{' '.join(f(c) for c in centre)}\" rpy=\"0.0 {f(pitch)} {f(yaw)}\"/>\n"
            f"      <geometry><capsule radius=\"{f(r)}\" length=\"{f(length)}\"/></geometry>\n")


def main():
    out = ['<?xml version="1.0"?>',
           "<!-- Written by assets/urdf/pusher_urdf.py (do not edit): the arm, object and goal of",
           "     Gymnasium's Pusher-v5 (pusher_v5.xml), masses and inertias from the geoms' densities as",
           "     MuJoCo's inertiafromgeom computes them. Joint armature 0.04 everywhere, damping as the",
           "     model's; only the wrist's three capsules and the object collide (frictionless, as the",
           "     model's condim 1), with each other and with the table the env adds. -->",
           '<robot name="pusher" xmlns:sacsim="urn:sacsim">',
           "  <sacsim:self_collision/>",
           '  <link name="world"/>']
    for name, parent, pos, joint, geoms, collides, density in BODIES:
        mass, com, t = body_inertial(geoms, density)
        out.append(f'  <link name="{name}">')
        out.append("    <inertial>")
        out.append(f'      <origin xyz="{" ".join(f(c) for c in com)}" rpy="0 0 0"/>')
        out.append(f'      <mass value="{f(mass)}"/>')
        out.append(f'      <inertia ixx="{f(t[0][0])}" ixy="{f(t[0][1])}" ixz="{f(t[0][2])}" '
                   f'iyy="{f(t[1][1])}" iyz="{f(t[1][2])}" izz="{f(t[2][2])}"/>')
        out.append("    </inertial>")
        for g in geoms:
            if g[0] == "sphere":
                body = (f'      <origin xyz="{" ".join(f(c) for c in g[2])}"/>\n'
                        f'      <geometry><sphere radius="{f(g[1])}"/></geometry>\n')
            elif g[0] == "capsule":
                body = capsule_collision(g[1], g[2], g[3])
            else:
                body = (f'      <origin xyz="{" ".join(f(c) for c in g[3])}"/>\n'
                        f'      <geometry><cylinder radius="{f(g[1])}" length="{f(2 * g[2])}"/></geometry>\n')
            out.append("    <visual>\n" + body + "    </visual>")
            if collides:
                out.append("    <collision>\n" + body + "    </collision>")
        if collides:
            out.append('    <sacsim:friction value="0"/>')
        out.append("  </link>")
        jname = joint[0] if joint else f"{name}_weld"
        out.append(f'  <joint name="{jname}" type="{joint[1] if joint else "fixed"}">')
        out.append(f'    <parent link="{parent}"/>')
        out.append(f'    <child link="{name}"/>')
        out.append(f'    <origin xyz="{" ".join(f(c) for c in pos)}" rpy="0 0 0"/>')
        if joint:
            _, _, axis, lo, hi, damping = joint
            effort = 2.0 if joint[1] == "revolute" else 0.0
            out.append(f'    <axis xyz="{" ".join(f(c) for c in axis)}"/>')
            out.append(f'    <limit lower="{f(lo)}" upper="{f(hi)}" effort="{f(effort)}" velocity="1000"/>')
            out.append(f'    <dynamics damping="{f(damping)}"/>')
            out.append('    <sacsim:armature value="0.04"/>')
        out.append("  </joint>")
    out.append("</robot>")
    print("\n".join(out))


if __name__ == "__main__":
    main()
