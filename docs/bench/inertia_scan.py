"""Which links of the project's URDF models rapier-urdf would give a mis-oriented inertia.

rapier-urdf builds a link's mass properties with parry's `MassProperties::with_inertia_matrix`,
whose 3x3 symmetric eigen decomposition (glamx 0.3, `SymmetricEigen3::eigenvector1`) returns the
x axis for the smallest moment's eigenvector when the largest squared cross product of the
columns of `I - l1 E` is below 1e-20. For a diagonal tensor that is wrong whenever the smallest
moment is not on x and the product of the other two moments' gaps to it is below 1e-10.
Prints every such link (and every tensor that is not diagonal, which takes the other branch).

Usage: python3 docs/bench/inertia_scan.py   (from the repository's root)
"""
import glob
import re

for path in sorted(glob.glob("assets/**/*.urdf", recursive=True)):
    text = open(path).read()
    for name, body in re.findall(r'<link name="([^"]+)">(.*?)</link>', text, re.S):
        m = re.search(r"<inertia ([^/]*)/>", body)
        if not m:
            continue
        a = {k: float(v) for k, v in re.findall(r'(\w+)="([^"]+)"', m.group(1))}
        if any(a.get(k, 0.0) for k in ("ixy", "ixz", "iyz")):
            print(f"{path}: {name}: not diagonal")
            continue
        moments = [a["ixx"], a["iyy"], a["izz"]]
        low = min(moments)
        axis = moments.index(low)
        gaps = [v - low for k, v in enumerate(moments) if k != axis]
        if axis != 0 and (gaps[0] * gaps[1]) ** 2 < 1e-20 and max(moments) > 0:
            print(f"{path}: {name}: moments {moments}: the smallest is on {'xyz'[axis]}, rapier puts it on x")
print(f"scanned {len(glob.glob('assets/**/*.urdf', recursive=True))} URDF files")
