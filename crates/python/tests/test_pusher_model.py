"""assets/urdf/pusher.urdf is Gymnasium's Pusher-v5 model: its generator reproduces it, and every
body's mass, centre of mass and principal inertia equal those MuJoCo compiles from pusher_v5.xml
(inertiafromgeom), as do the joints' order, axes, ranges, damping and armature."""
import os
import pathlib
import subprocess
import sys
import xml.etree.ElementTree as ET

import gymnasium
import mujoco
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[3]
URDF = ROOT / "assets" / "urdf" / "pusher.urdf"
XML = os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets", "pusher_v5.xml")


def test_the_generator_writes_the_shipped_file():
    out = subprocess.run([sys.executable, str(ROOT / "assets" / "urdf" / "pusher_urdf.py")],
                         check=True, capture_output=True, text=True).stdout
    assert out == URDF.read_text()


def test_every_body_has_mujocos_mass_and_inertia():
    m = mujoco.MjModel.from_xml_path(XML)
    links = {l.get("name"): l for l in ET.parse(URDF).getroot().findall("link")}
    assert m.nbody - 1 == len([n for n in links if n not in ("world", "object_slide_y", "goal_slide_y")])
    for b in range(1, m.nbody):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)
        inertial = links[name].find("inertial")
        mass = float(inertial.find("mass").get("value"))
        com = np.array([float(x) for x in inertial.find("origin").get("xyz").split()])
        a = {k: float(v) for k, v in inertial.find("inertia").attrib.items()}
        tensor = np.array([[a["ixx"], a["ixy"], a["ixz"]],
                           [a["ixy"], a["iyy"], a["iyz"]],
                           [a["ixz"], a["iyz"], a["izz"]]])
        assert abs(mass - m.body_mass[b]) <= 1e-12 * m.body_mass[b], name
        np.testing.assert_allclose(com, m.body_ipos[b], atol=1e-12, err_msg=name)
        np.testing.assert_allclose(np.sort(np.linalg.eigvalsh(tensor)), np.sort(m.body_inertia[b]),
                                   rtol=1e-9, err_msg=name)
        # The principal axes too: MuJoCo's iquat turns its diagonal into the tensor.
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, m.body_iquat[b])
        rot = rot.reshape(3, 3)
        np.testing.assert_allclose(rot @ np.diag(m.body_inertia[b]) @ rot.T, tensor,
                                   atol=1e-9 * max(1e-300, np.abs(tensor).max()), err_msg=name)


def test_the_joints_are_mujocos_in_its_order():
    m = mujoco.MjModel.from_xml_path(XML)
    joints = [j for j in ET.parse(URDF).getroot().findall("joint") if j.get("type") != "fixed"]
    assert len(joints) == m.njnt == m.nv == 11
    for i, j in enumerate(joints):
        assert j.get("name") == mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, i)
        axis = [float(x) for x in j.find("axis").get("xyz").split()]
        np.testing.assert_allclose(axis, m.jnt_axis[i])
        limit = j.find("limit")
        np.testing.assert_allclose([float(limit.get("lower")), float(limit.get("upper"))], m.jnt_range[i])
        assert float(j.find("dynamics").get("damping")) == m.dof_damping[i]
        armature = j.find("{urn:sacsim}armature")
        assert float(armature.get("value")) == m.dof_armature[i]
