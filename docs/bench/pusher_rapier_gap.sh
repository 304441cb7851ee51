#!/usr/bin/env bash
# Where rapier's contact-free Pusher leaves MuJoCo's recording, measured in rapier: the 24
# recorded cases (`pusher_fidelity`, as `sacsim bench fidelity --env pusher` computes it) at 1,
# 2 and 4 substeps, on a copy of this commit with one thing changed at a time (in the copy only):
#   rapier: stock (rapier3d 0.36.1 as the product builds it), or with the Coriolis term
#     explicit: a multibody's free acceleration solved with its mass matrix plus damping and
#     armature, without the implicit Coriolis term and its energy guard (MuJoCo's Euler,
#     `(M + h D)^-1`);
#   limits: hard (the product's Pusher); soft, `<sacsim:soft_limit engine="rapier">` on the arm's
#     seven joints with MuJoCo's default solref 0.02 1 and solimp 0.9 0.95 0.001 0.5 2 (the
#     recording's), as sacsim's rapier backend integrates them (an implicit spring per joint,
#     switched in segments); or those soft limits applied as MuJoCo's Euler applies them: each
#     joint's limit torque `-d I (a0 + b u + k x)` from the state at the start of the 0.01 s
#     step, held over it, one joint at a time (meaningful at 1 substep, MuJoCo's scheme); or
#     solved together as MuJoCo solves them: the chain engine's limit rows (its M(q), bias and
#     projected Gauss-Seidel) at rapier's state at the start of the step, their torques held
#     over it. Last, that best variant once more with rapier in f64 (rapier3d-f64), to tell its
#     f32 apart from the rest.
# The MuJoCo side of the same question is docs/bench/pusher_rapier_gap.py.
#   bash docs/bench/pusher_rapier_gap.sh > docs/bench/pusher_rapier_gap.txt
set -euo pipefail
WORK=${WORK:-$(mktemp -d /tmp/pusher-rapier-gap.XXXXXX)}
REPO=$(git rev-parse --show-toplevel)
echo "# bash docs/bench/pusher_rapier_gap.sh on $(git -C "$REPO" rev-parse --short HEAD), $(date -u), copy in $WORK"
git clone -q "$REPO" "$WORK/repo"
cd "$WORK/repo"
cargo fetch -q
RAPIER=$(cargo metadata --format-version 1 | python3 -c 'import json,sys; print(next(p["manifest_path"] for p in json.load(sys.stdin)["packages"] if p["name"] == "rapier3d").rsplit("/", 1)[0])')
cp -r "$RAPIER" vendor-rapier3d
printf '\n[patch.crates-io]\nrapier3d = { path = "vendor-rapier3d" }\n' >> Cargo.toml
cat > crates/envs/examples/pusher_rapier_gap.rs <<'RS'
//! The Pusher's contact-free fidelity at 1, 2 and 4 rapier substeps (docs/bench/pusher_rapier_gap.sh).
use sacsim_envs::{PusherFile, PusherOptions, pusher_fidelity, rollout_pusher};
fn main() {
    let file: PusherFile =
        serde_json::from_str(sacsim_envs::golden::PUSHER_V5_MUJOCO_CASES).unwrap();
    for substeps in [1, 2, 4] {
        let (mut worst, mut ret, mut line) = (0f64, 0f64, String::new());
        for case in &file.cases {
            let o = PusherOptions { substeps, ..PusherOptions::default() };
            let f = pusher_fidelity(case, o).unwrap();
            line += &format!(" {:.1}", f.mean_tip_error * 1e3);
            if !f.pushes {
                worst = worst.max(f.mean_tip_error);
                let e = (f.episode_return - f.reference_return).abs() / f.reference_return.abs();
                ret = ret.max(e);
            }
        }
        println!(
            "  {substeps} substeps: contact-free cases: worst mean tips_arm error {:.2} mm, worst return error {:.2}%",
            worst * 1e3,
            ret * 100.0
        );
        println!("    per case (mm):{line}");
    }
    // Where cases 6 and 18 first leave the recording, at 1 substep: the first step a joint is
    // 0.01 rad off, and how far past its limit it is in each.
    let limits = [
        (-2.2854, 1.714602),
        (-0.5236, 1.3963),
        (-1.5, 1.7),
        (-2.3213, 0.0),
        (-1.5, 1.5),
        (-1.094, 0.0),
        (-1.5, 1.5),
    ];
    for i in [6, 18] {
        let case = &file.cases[i];
        let o = PusherOptions { substeps: 1, ..PusherOptions::default() };
        let ours = rollout_pusher(case, o).unwrap();
        let past = |j: usize, q: f64| (q - limits[j].1).max(limits[j].0 - q).max(0.0);
        let first = ours.steps.iter().zip(&case.steps).enumerate().find_map(|(k, (a, b))| {
            (0..7).find(|&j| (a.qpos[j] - b.qpos[j]).abs() > 0.01).map(|j| (k, j, a, b))
        });
        match first {
            Some((k, j, a, b)) => println!(
                "  case {i}, 1 substep: joint {j} is first 0.01 rad off, at step {k}: past its limit by {:.3} rad here, {:.3} rad in MuJoCo",
                past(j, a.qpos[j]),
                past(j, b.qpos[j])
            ),
            None => println!("  case {i}, 1 substep: no joint is ever 0.01 rad off"),
        }
    }
}
RS
run() {
  echo "## $1"
  cargo build -q --release -p sacsim-envs --example pusher_rapier_gap 2>/dev/null
  ./target/release/examples/pusher_rapier_gap
}
coriolis() {
  python3 - <<'PY'
p = "vendor-rapier3d/src/dynamics/joint/multibody_joint/multibody.rs"
s = open(p).read()
old = """                self.acc_inv_augmented_mass.solve_mut(accs);
            });

        if check_implicit_coriolis_divergence {"""
new = """                self.inv_augmented_mass.solve_mut(accs);
            });

        if false && check_implicit_coriolis_divergence {"""
assert s.count(old) == 1, "rapier's update_acceleration changed: the patch needs a look"
open(p, "w").write(s.replace(old, new))
PY
}
soft_limits() {
  python3 - <<'PY'
import re
p = "assets/urdf/pusher.urdf"
s = open(p).read()
s, n = re.subn(r'<limit lower="[^"]*" upper="[^"]*" effort="2.0" velocity="1000"/>',
               lambda m: m.group(0) + '\n    <sacsim:soft_limit engine="rapier" solref="0.02 1" solimp="0.9 0.95 0.001 0.5 2"/>', s)
assert n == 7, n
open(p, "w").write(s)
PY
}
explicit_limits() {
  git apply <<'PATCH'
--- a/crates/sim/src/engine/rapier/mod.rs
+++ b/crates/sim/src/engine/rapier/mod.rs
@@ -238,7 +238,7 @@ impl RapierBackend {
             slots,
             link_bodies,
             displacement: vec![0.0; dof],
-            effort_scale: vec![1.0; dof],
+            effort_scale: vec![0.0; dof],
             has_soft_limits,
         };
         let zeros = vec![0.0; dof];
@@ -363,10 +363,10 @@ impl RapierBackend {
             .get(h)
             .expect("multibody exists");
         for (i, (s, &u)) in self.slots.iter().zip(controls).enumerate() {
-            if u == 0.0 {
+            let effort = s.gear * u as Real + self.effort_scale[i];
+            if effort == 0.0 {
                 continue;
             }
-            let effort = s.gear * u as Real * self.effort_scale[i];
             let Some(link) = mb.link(s.link) else {
                 continue;
             };
--- a/crates/sim/src/engine/rapier/soft_limit.rs
+++ b/crates/sim/src/engine/rapier/soft_limit.rs
@@ -89,32 +89,25 @@ impl RapierBackend {
     /// where the joint crosses, not only at step boundaries. Segments keep substeps no longer
     /// than the step's; a step that crosses nothing is one segment, as without soft limits.
     pub(super) fn step_with_soft_limits(&mut self, controls: &[f64]) {
-        let (dt, substeps) = (self.params.dt, self.params.substeps.max(1));
-        let h = dt / substeps as f64;
-        let mut left = dt;
-        for segment in 0..MAX_SEGMENTS {
-            let cross = self.update_soft_limits(controls, left);
-            self.apply_efforts(controls);
-            let seg = match cross {
-                // Just past the crossing, so the next segment sees the joint on the far side.
-                Some(t) if segment + 1 < MAX_SEGMENTS && t + 1e-9 < left - 0.25 * h => {
-                    (t + 1e-9).max(0.25 * h)
-                }
-                _ => left,
-            };
-            // Substeps no longer than h; a whole step keeps exactly `substeps` (seg / h can come
-            // out a hair above the integer, e.g. 1/60 s in 7).
-            let n = ((seg / h - 1e-9).ceil() as usize).max(1);
-            self.world.integration_parameters.dt = seg as Real;
-            self.world.integration_parameters.num_solver_iterations = n;
-            self.world.step();
-            left -= seg;
-            if left <= 1e-12 {
-                break;
+        // This variant: effort_scale[i] holds joint i's limit torque, added to its effort.
+        let h = self.multibody.unwrap();
+        let (mb, _) = self.world.multibody_joints.get_mut(h).unwrap();
+        for (i, s) in self.slots.iter().enumerate() {
+            self.effort_scale[i] = 0.0;
+            let Some((soft, inertia)) = &s.soft else { continue };
+            let q = mb.link(s.link).map_or(0.0, |l| l.joint.coords()[s.coord] as f64);
+            let v = mb.generalized_velocity()[s.assembly] as f64;
+            let effort = s.gear as f64 * controls[i];
+            let (x, side) = if q > s.limits[1] { (q - s.limits[1], 1.0) } else if q < s.limits[0] { (s.limits[0] - q, -1.0) } else { continue };
+            let (d, k, b) = soft.coefficients(x);
+            let a0 = side * (effort - s.damping as f64 * v) / inertia;
+            let f = a0 + b * side * v + k * x;
+            if f > 0.0 {
+                self.effort_scale[i] = (-side * d * inertia * f) as Real;
             }
         }
-        self.world.integration_parameters.dt = dt as Real;
-        self.world.integration_parameters.num_solver_iterations = substeps;
+        self.apply_efforts(controls);
+        self.world.step();
     }
 
     /// Sets every soft limit's spring, damping and effort scale for its joint's current
PATCH
}
coupled_limits() {
  git apply <<'PATCH'
--- a/crates/sim/src/engine/chain/mod.rs
+++ b/crates/sim/src/engine/chain/mod.rs
@@ -316,6 +316,24 @@ impl Chain {
     }
 }
 
+impl Chain {
+    /// MuJoCo's limit torques at (q, qd) with controls u, its rows solved together.
+    pub(crate) fn limit_torques(&mut self, q: &[f64], qd: &[f64], u: &[f64]) -> Vec<f64> {
+        self.set_state(q, qd);
+        let n = self.dof();
+        let mut w = std::mem::take(&mut self.work);
+        w.kin.clone_from(&self.kin);
+        let mut qdd = vec![0.0; n];
+        self.acceleration(q, qd, u, &mut w, &mut qdd, false);
+        let mut t = vec![0.0; n];
+        for (&(j, side, _), f) in w.rows.iter().zip(&w.row_force) {
+            t[j] += side * f;
+        }
+        self.work = w;
+        t
+    }
+}
+
 impl Backend for Chain {
     fn dof(&self) -> usize {
         self.dofs.len()
--- a/crates/sim/src/engine/rapier/soft_limit.rs
+++ b/crates/sim/src/engine/rapier/soft_limit.rs
@@ -89,22 +89,25 @@
     /// where the joint crosses, not only at step boundaries. Segments keep substeps no longer
     /// than the step's; a step that crosses nothing is one segment, as without soft limits.
     pub(super) fn step_with_soft_limits(&mut self, controls: &[f64]) {
-        // This variant: effort_scale[i] holds joint i's limit torque, added to its effort.
-        let h = self.multibody.unwrap();
-        let (mb, _) = self.world.multibody_joints.get_mut(h).unwrap();
-        for (i, s) in self.slots.iter().enumerate() {
-            self.effort_scale[i] = 0.0;
-            let Some((soft, inertia)) = &s.soft else { continue };
-            let q = mb.link(s.link).map_or(0.0, |l| l.joint.coords()[s.coord] as f64);
-            let v = mb.generalized_velocity()[s.assembly] as f64;
-            let effort = s.gear as f64 * controls[i];
-            let (x, side) = if q > s.limits[1] { (q - s.limits[1], 1.0) } else if q < s.limits[0] { (s.limits[0] - q, -1.0) } else { continue };
-            let (d, k, b) = soft.coefficients(x);
-            let a0 = side * (effort - s.damping as f64 * v) / inertia;
-            let f = a0 + b * side * v + k * x;
-            if f > 0.0 {
-                self.effort_scale[i] = (-side * d * inertia * f) as Real;
+        // This variant: the limit torques of MuJoCo's rows, solved together by the chain engine at rapier's state.
+        thread_local! {
+            static CHAIN: std::cell::RefCell<Option<crate::engine::chain::Chain>> = const { std::cell::RefCell::new(None) };
+        }
+        let q = self.q();
+        let mut qd = vec![0.0; q.len()];
+        crate::engine::Backend::qd_into(self, &mut qd);
+        let t = CHAIN.with(|c| {
+            let mut c = c.borrow_mut();
+            if c.is_none() {
+                *c = Some(
+                    crate::engine::chain::Chain::new(&self.description, self.params.gravity)
+                        .unwrap(),
+                );
             }
+            c.as_mut().unwrap().limit_torques(&q, &qd, controls)
+        });
+        for i in 0..self.slots.len() {
+            self.effort_scale[i] = t[i] as Real;
         }
         self.apply_efforts(controls);
         self.world.step();
PATCH
}
stock() {
  cp "$RAPIER/src/dynamics/joint/multibody_joint/multibody.rs" vendor-rapier3d/src/dynamics/joint/multibody_joint/multibody.rs
}
run "stock rapier, hard limits (the product)"
coriolis
run "explicit Coriolis, hard limits"
stock
soft_limits
run "stock rapier, soft limits as sacsim's rapier backend integrates them"
coriolis
run "explicit Coriolis, soft limits as sacsim's rapier backend integrates them"
stock
explicit_limits
run "stock rapier, soft limits as MuJoCo's Euler applies them"
coriolis
run "explicit Coriolis, soft limits as MuJoCo's Euler applies them"
stock
coupled_limits
run "stock rapier, soft limits solved together as MuJoCo does (the chain engine's rows at rapier's state)"
coriolis
run "explicit Coriolis, soft limits solved together as MuJoCo does (the chain engine's rows at rapier's state)"
# The same in f64: rapier3d-f64 0.36.1 (fetched through a throwaway manifest), renamed rapier3d,
# with the Coriolis patch; rapier3d-mjcf and sacsim's contacts each name one f32 constant.
mkdir -p "$WORK/f64/src"
printf '[package]\nname = "f"\nversion = "0.1.0"\nedition = "2021"\n[dependencies]\nrapier3d-f64 = "=0.36.1"\n' > "$WORK/f64/Cargo.toml"
echo 'fn main() {}' > "$WORK/f64/src/main.rs"
RAPIER_F64=$(cd "$WORK/f64" && cargo metadata --format-version 1 | python3 -c 'import json,sys; print(next(p["manifest_path"] for p in json.load(sys.stdin)["packages"] if p["name"] == "rapier3d-f64").rsplit("/", 1)[0])')
MJCF=$(cargo metadata --format-version 1 | python3 -c 'import json,sys; print(next(p["manifest_path"] for p in json.load(sys.stdin)["packages"] if p["name"] == "rapier3d-mjcf").rsplit("/", 1)[0])')
rm -rf vendor-rapier3d
cp -r "$RAPIER_F64" vendor-rapier3d
rm -f vendor-rapier3d/Cargo.lock
sed -i 's/^name = "rapier3d-f64"/name = "rapier3d"/; s/^name = "rapier3d_f64"/name = "rapier3d"/' vendor-rapier3d/Cargo.toml
cp -r "$MJCF" vendor-rapier3d-mjcf
sed -i 's/std::f32::consts::FRAC_PI_2)/std::f64::consts::FRAC_PI_2)/' vendor-rapier3d-mjcf/src/loader/geom.rs crates/sim/src/engine/rapier/contacts.rs
printf 'rapier3d-mjcf = { path = "vendor-rapier3d-mjcf" }\n' >> Cargo.toml
coriolis
run "explicit Coriolis, soft limits solved together as MuJoCo does, rapier in f64"
# And with each link's inertia handed to rapier as its principal frame. rapier-urdf builds a
# link's mass properties with `MassProperties::with_inertia_matrix`, whose symmetric eigen
# decomposition (glamx 0.3) falls back to the x axis when the cross products it normalises are
# below an absolute 1e-20: the wrist flex link's tensor (1.34e-6, 2.39e-7, 1.34e-6 kg m^2) gets
# its smallest moment on x, not y. A diagonal tensor is its own principal frame.
# From 9be36e0 on, the product does this itself (`link_mass_properties` in the rapier backend):
# on such a commit every row already has the fix, the inertia rows repeat the ones before them,
# and the function says so. docs/bench/pusher_rapier_gap.txt is from before the fix.
inertia() {
if grep -q "fn link_mass_properties" crates/sim/src/engine/rapier/mod.rs; then
    echo "(the rapier backend already sets each link's principal inertia frame: nothing to patch)"
    return
fi
python3 - <<'PY'
p = "crates/sim/src/engine/rapier/mod.rs"
s = open(p).read()
old = """            if link.inertial_origin.rotation != [0.0, 0.0, 0.0, 1.0] && link.mass > 0.0 {"""
new = """            let diagonal = link.inertia[0][1] == 0.0 && link.inertia[0][2] == 0.0 && link.inertia[1][2] == 0.0;
            if link.inertial_origin.rotation == [0.0, 0.0, 0.0, 1.0] && link.mass > 0.0 && diagonal {
                let [x, y, z] = link.inertial_origin.translation.map(|v| v as Real);
                let [ix, iy, iz] = [0, 1, 2].map(|k| link.inertia[k][k] as Real);
                let props = MassProperties::with_principal_inertia_frame(
                    Vector::new(x, y, z),
                    link.mass as Real,
                    Vector::new(ix, iy, iz),
                    Rotation::IDENTITY,
                );
                if let Some(rb) = world.bodies.get_mut(h) {
                    rb.set_additional_mass_properties(props, false);
                }
            } else if link.inertial_origin.rotation != [0.0, 0.0, 0.0, 1.0] && link.mass > 0.0 {"""
assert s.count(old) == 1, "the rapier backend's mass-property loop changed: the patch needs a look"
open(p, "w").write(s.replace(old, new))
PY
}
inertia
run "explicit Coriolis, soft limits solved together, each link's inertia as its principal frame, rapier in f64"
# Back to this commit's crates and stock rapier in f32, then that fix alone, then all three.
git checkout -q -- crates assets
rm -rf vendor-rapier3d vendor-rapier3d-mjcf
cp -r "$RAPIER" vendor-rapier3d
sed -i '/^rapier3d-mjcf = { path = "vendor-rapier3d-mjcf" }$/d' Cargo.toml
inertia
run "stock rapier, hard limits, each link's inertia as its principal frame (the product with that fix alone)"
soft_limits
explicit_limits
coupled_limits
coriolis
run "explicit Coriolis, soft limits solved together, each link's inertia as its principal frame, rapier in f32"
