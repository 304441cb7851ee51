//! Contacts on rapier: a box resting on a plane stays put, a link hitting a free body hands it
//! the momentum a known mass ratio predicts, links of one robot never touch their parents, a
//! robot with nothing to touch steps as if it had no collision geometry, links' colliders follow
//! `set_state`, and contacts are deterministic whatever the number of threads.

use std::path::Path;

use sacsim_sim::{
    BodyRef, EngineKind, ObjectInfo, RobotDescription, Shape, SimParameters, Simulation,
    StaticInfo, Surroundings, Transform,
};

fn robot(text: &str) -> RobotDescription {
    RobotDescription::from_str_with_base(text, "contacts.urdf", Path::new(".")).unwrap()
}

fn at(x: f64, y: f64, z: f64) -> Transform {
    Transform {
        translation: [x, y, z],
        rotation: [0.0, 0.0, 0.0, 1.0],
    }
}

/// A robot that is only a fixed base, far from everything.
const BASE_ONLY: &str = r#"<robot name="base"><link name="base"/></robot>"#;

fn ground() -> StaticInfo {
    StaticInfo {
        name: "ground".into(),
        shape: Shape::Plane,
        friction: 1.0,
        pose: Transform::IDENTITY,
    }
}

fn params(gravity: [f64; 3]) -> SimParameters {
    SimParameters {
        dt: 0.01,
        substeps: 4,
        gravity,
        engine: EngineKind::Rapier,
        ..SimParameters::default()
    }
}

/// A 10 cm box of 1 kg dropped onto a plane from touching: after 10 s it sits within rapier's
/// allowed linear error (1 mm), has not drifted sideways, and is still upright.
#[test]
fn a_box_resting_on_a_plane_neither_sinks_nor_drifts() {
    let half = 0.05;
    let surroundings = Surroundings {
        objects: vec![ObjectInfo {
            name: "box".into(),
            shape: Shape::Box {
                half_extents: [half; 3],
            },
            mass: 1.0,
            friction: 1.0,
            pose: at(0.3, -0.2, half),
        }],
        statics: vec![ground()],
        ..Default::default()
    };
    let mut sim =
        Simulation::with_surroundings(robot(BASE_ONLY), surroundings, params([0.0, 0.0, -9.81]))
            .unwrap();
    let mut deepest: f64 = 0.0;
    for _ in 0..1000 {
        sim.step(&[]).unwrap();
        let z = sim.object_state(0).unwrap().pose.translation[2];
        deepest = deepest.max(half - z);
    }
    let s = sim.object_state(0).unwrap();
    let [x, y, z] = s.pose.translation;
    assert!(half - z < 1e-3 && z - half < 1e-3, "box centre at z = {z}");
    assert!(deepest < 1e-3, "sank {deepest} m at worst");
    assert!(
        (x - 0.3).abs() < 1e-4 && (y + 0.2).abs() < 1e-4,
        "drifted to {x}, {y}"
    );
    assert!(
        s.pose.rotation[3].abs() > 1.0 - 1e-6,
        "tilted: {:?}",
        s.pose.rotation
    );
    let speed = s.linvel.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(speed < 1e-3, "still moving at {speed} m/s");
    let contacts = sim.contacts();
    assert!(!contacts.is_empty(), "resting on nothing");
    for c in &contacts {
        assert!(
            c.bodies.contains(&BodyRef::Object(0)) && c.bodies.contains(&BodyRef::Static(0)),
            "{c:?}"
        );
    }
}

/// A ram on a slider: a 1 kg link with a sphere, at 1 m/s along x.
fn ram(mass: f64) -> String {
    format!(
        r#"<robot name="ram"><link name="base"/>
<link name="ram"><inertial><mass value="{mass}"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
<collision><geometry><sphere radius="0.05"/></geometry></collision><sacsim:friction xmlns:sacsim="urn:sacsim" value="0"/></link>
<joint name="slide" type="prismatic"><parent link="base"/><child link="ram"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="10" velocity="10"/></joint>
</robot>"#
    )
}

fn ram_and_puck(ram_mass: f64, puck_mass: f64) -> Simulation {
    let surroundings = Surroundings {
        objects: vec![ObjectInfo {
            name: "puck".into(),
            shape: Shape::Sphere { radius: 0.05 },
            mass: puck_mass,
            friction: 0.0,
            pose: at(0.3, 0.0, 0.0),
        }],
        statics: Vec::new(),
        ..Default::default()
    };
    let mut sim =
        Simulation::with_surroundings(robot(&ram(ram_mass)), surroundings, params([0.0; 3]))
            .unwrap();
    sim.set_state(&[0.0], &[1.0]).unwrap();
    sim
}

/// The ram (1 kg at 1 m/s) hits a resting puck of 3 kg head on. Contacts have no restitution,
/// so the two move on together at the common velocity that conserves momentum, 1 / (1 + 3).
#[test]
fn a_link_hitting_a_free_body_hands_it_the_momentum_of_the_mass_ratio() {
    for (m1, m2) in [(1.0, 3.0), (2.0, 1.0)] {
        let mut sim = ram_and_puck(m1, m2);
        let mut touched = false;
        for _ in 0..100 {
            sim.step(&[0.0]).unwrap();
            touched |= !sim.contacts().is_empty();
        }
        assert!(touched, "the ram never touched the puck");
        let want = m1 * 1.0 / (m1 + m2);
        let puck = sim.object_state(0).unwrap().linvel;
        let ram = sim.qd()[0];
        assert!(
            (puck[0] - want).abs() < 0.02 * want,
            "{m1} kg on {m2} kg: puck at {puck:?}, expected {want} m/s"
        );
        assert!(puck[1].abs() < 1e-6 && puck[2].abs() < 1e-6, "{puck:?}");
        let momentum = m1 * ram + m2 * puck[0];
        assert!(
            (momentum - m1).abs() < 0.01 * m1,
            "momentum {momentum}, was {m1}"
        );
    }
}

/// A link's collider moves with `set_state`, and a new simulation remembers no contact from its
/// own build. The ram's `q = 0` pose lies inside a resting puck; the ram is set 0.5 m away (and,
/// in the second round, the history forgotten, which rebuilds the world), and one step later
/// the puck is still at rest and nothing touches. (rapier's multibody moves its links' bodies
/// without their colliders, and the build's warm-up step found the ram inside the puck: either
/// would kick the puck away.)
#[test]
fn set_state_moves_the_links_colliders_and_a_new_world_remembers_no_contact() {
    for forget in [false, true] {
        let surroundings = Surroundings {
            objects: vec![ObjectInfo {
                name: "puck".into(),
                shape: Shape::Sphere { radius: 0.05 },
                mass: 1.0,
                friction: 0.0,
                pose: at(0.02, 0.0, 0.0),
            }],
            statics: Vec::new(),
            ..Default::default()
        };
        let mut sim =
            Simulation::with_surroundings(robot(&ram(1.0)), surroundings, params([0.0; 3]))
                .unwrap();
        sim.set_state(&[-0.5], &[0.0]).unwrap();
        if forget {
            sim.forget_history();
        }
        let rest = sim.object_state(0).unwrap();
        assert_eq!(rest.linvel, [0.0; 3]);
        for step in 0..3 {
            sim.step(&[0.0]).unwrap();
            let puck = sim.object_state(0).unwrap();
            assert_eq!(
                (puck.pose.translation, puck.linvel),
                (rest.pose.translation, [0.0; 3]),
                "forget {forget}, step {step}: the puck was hit"
            );
            assert!(
                sim.contacts().is_empty(),
                "forget {forget}, step {step}: {:?}",
                sim.contacts()
            );
        }
        assert_eq!(sim.q(), vec![-0.5]);
    }
}

/// Three links whose boxes overlap: base-upper and upper-lower are joined by joints, base and
/// lower are not. With `<sacsim:self_collision/>` only the pair no joint joins touches; without
/// it no pair of links does.
#[test]
fn links_never_touch_their_parents_and_touch_each_other_only_when_asked() {
    let arm = |self_collision: &str| {
        let link = |name: &str| {
            format!(
                r#"<link name="{name}"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
<collision><geometry><box size="0.2 0.2 0.2"/></geometry></collision></link>"#
            )
        };
        format!(
            r#"<robot name="arm" xmlns:sacsim="urn:sacsim">{self_collision}{}{}{}
<joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><origin xyz="0.15 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
<joint name="elbow" type="revolute"><parent link="upper"/><child link="lower"/><origin xyz="-0.1 0.1 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#,
            link("base"),
            link("upper"),
            link("lower")
        )
    };
    let far = Surroundings {
        objects: Vec::new(),
        statics: vec![StaticInfo {
            pose: at(0.0, 0.0, -10.0),
            ..ground()
        }],
        ..Default::default()
    };
    let links_touching = |text: &str| {
        let mut sim =
            Simulation::with_surroundings(robot(text), far.clone(), params([0.0; 3])).unwrap();
        let mut pairs = std::collections::BTreeSet::new();
        for _ in 0..5 {
            sim.step(&[0.0, 0.0]).unwrap();
            for c in sim.contacts() {
                if let [BodyRef::Link(a), BodyRef::Link(b)] = c.bodies {
                    pairs.insert((a.min(b), a.max(b)));
                }
            }
        }
        pairs
    };
    // Links in file order: base 0, upper 1, lower 2.
    assert_eq!(
        links_touching(&arm("<sacsim:self_collision/>")),
        [(0, 2)].into_iter().collect()
    );
    assert!(links_touching(&arm("")).is_empty());
}

/// A 3-link arm with collision geometry and nothing around it steps bit for bit as the same
/// arm without collision geometry: nothing is built for contacts that cannot happen.
#[test]
fn a_robot_with_nothing_to_touch_steps_as_one_without_collision_geometry() {
    let arm = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/urdf/planar3.urdf"
    ))
    .unwrap();
    let with_geometry = arm.replace(
        "</inertial>",
        r#"</inertial><collision><geometry><box size="0.05 0.05 0.3"/></geometry></collision>"#,
    );
    assert_ne!(arm, with_geometry);
    let run = |text: &str| {
        let d = RobotDescription::from_str_with_base(
            text,
            "planar3.urdf",
            Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/urdf")),
        )
        .unwrap();
        let dof = d.movable_joints().count();
        let mut sim = Simulation::new(d, params([0.0, 0.0, -9.81])).unwrap();
        let mut bits = Vec::new();
        for i in 0..200 {
            let u: Vec<f64> = (0..dof)
                .map(|j| ((i * (j + 1)) as f64 * 0.1).sin())
                .collect();
            sim.step(&u).unwrap();
            bits.extend(sim.q().iter().chain(&sim.qd()).map(|x| x.to_bits()));
        }
        bits
    };
    let d = robot(&with_geometry.replace("../meshes", "."));
    assert!(d.links.iter().any(|l| !l.collisions.is_empty()));
    assert_eq!(run(&arm), run(&with_geometry));
}

/// Every contact scene steps the same bits on one thread and on four at once.
#[test]
fn contacts_are_deterministic_for_any_thread_count() {
    let history = || {
        let mut sim = ram_and_puck(1.0, 3.0);
        let mut bits = Vec::new();
        for _ in 0..100 {
            sim.step(&[0.3]).unwrap();
            let s = sim.object_state(0).unwrap();
            bits.extend(
                s.pose
                    .translation
                    .iter()
                    .chain(&s.pose.rotation)
                    .chain(&s.linvel)
                    .chain(&sim.q())
                    .map(|x| x.to_bits()),
            );
        }
        bits
    };
    let alone = history();
    let together: Vec<Vec<u64>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..4).map(|_| s.spawn(history)).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for t in together {
        assert_eq!(t, alone);
    }
}

/// The chain engine simulates no contacts: surroundings or self-collision are refused, naming
/// the engine; objects out of range are refused naming the object.
#[test]
fn what_cannot_be_simulated_is_refused_by_name() {
    let surroundings = Surroundings {
        objects: Vec::new(),
        statics: vec![ground()],
        ..Default::default()
    };
    let chain = SimParameters {
        engine: EngineKind::Chain,
        ..params([0.0; 3])
    };
    let e = Simulation::with_surroundings(robot(&ram(1.0)), surroundings, chain)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("contacts.urdf") && e.contains("the chain engine simulates no contacts"),
        "{e}"
    );
    let bad = Surroundings {
        objects: vec![ObjectInfo {
            name: "cube".into(),
            shape: Shape::Box {
                half_extents: [0.02, -0.02, 0.02],
            },
            mass: 1.0,
            friction: 0.5,
            pose: Transform::IDENTITY,
        }],
        statics: Vec::new(),
        ..Default::default()
    };
    let e = Simulation::with_surroundings(robot(BASE_ONLY), bad.clone(), params([0.0; 3]))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("object 'cube'") && e.contains("half extent y"),
        "{e}"
    );
    let mut heavy = bad;
    heavy.objects[0].shape = Shape::Sphere { radius: 0.02 };
    heavy.objects[0].mass = -1.0;
    let e = Simulation::with_surroundings(robot(BASE_ONLY), heavy, params([0.0; 3]))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("object 'cube'") && e.contains("mass is -1"),
        "{e}"
    );
    let mut sim = ram_and_puck(1.0, 1.0);
    assert!(sim.object_state(1).is_err());
    let mut s = sim.object_state(0).unwrap();
    s.linvel[0] = f64::NAN;
    assert!(sim.set_object_state(0, &s).is_err());
}

/// URDF collision primitives are read with the link's friction; a mesh that cannot be read is
/// skipped with a warning.
#[test]
fn collision_primitives_are_read_from_the_urdf() {
    let d = robot(
        r#"<robot name="r" xmlns:sacsim="urn:sacsim"><link name="a">
<collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.02" length="0.3"/></geometry></collision>
<collision><geometry><mesh filename="nowhere.stl"/></geometry></collision>
<sacsim:friction value="0.4"/></link></robot>"#,
    );
    assert_eq!(d.links[0].collisions.len(), 1);
    let c = &d.links[0].collisions[0];
    assert_eq!(
        c.shape,
        Shape::Cylinder {
            radius: 0.02,
            half_height: 0.15
        }
    );
    assert_eq!((c.friction, c.origin.translation), (0.4, [0.0, 0.0, 0.1]));
    assert!(
        d.warnings
            .iter()
            .any(|w| w.contains("collision mesh") && w.contains("nowhere.stl")),
        "{:?}",
        d.warnings
    );
}

/// A cube of side 0.2 as a Wavefront OBJ (8 vertices, 12 triangles).
const CUBE_OBJ: &str = "o cube
v -0.1 -0.1 -0.1
v 0.1 -0.1 -0.1
v 0.1 0.1 -0.1
v -0.1 0.1 -0.1
v -0.1 -0.1 0.1
v 0.1 -0.1 0.1
v 0.1 0.1 0.1
v -0.1 0.1 0.1
f 1 2 3\nf 1 3 4\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8
";

/// A binary STL of one tetrahedron (0,0,0), (1,0,0), (0,1,0), (0,0,1) in mm, four faces.
fn tetra_stl() -> Vec<u8> {
    let v = [
        [0.0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
    let mut out = vec![0u8; 80];
    out.extend_from_slice(&(faces.len() as u32).to_le_bytes());
    for f in faces {
        out.extend_from_slice(&[0u8; 12]);
        for i in f {
            for c in v[i] {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
        out.extend_from_slice(&[0u8; 2]);
    }
    out
}

/// Collision meshes collide as their convex hulls (parry3d's): an OBJ cube scaled to 0.2 x 0.2 x
/// 0.1 on a vertical slider comes to rest on a plane at its half height, as the same box as a
/// primitive does; a binary STL is read too; a mesh that cannot be read costs its collision
/// with a warning naming it, never the load.
#[test]
fn collision_meshes_collide_as_their_convex_hulls() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("meshes");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("cube.obj"), CUBE_OBJ).unwrap();
    std::fs::write(dir.join("tetra.stl"), tetra_stl()).unwrap();
    std::fs::write(dir.join("cube.dae"), "<COLLADA/>").unwrap();
    let slider = |geometry: &str| {
        format!(
            r#"<robot name="drop"><link name="base"/>
<link name="block"><inertial><mass value="1"/><inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.007"/></inertial>
<collision><geometry>{geometry}</geometry></collision></link>
<joint name="z" type="prismatic"><parent link="base"/><child link="block"/><origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
<limit lower="-1" upper="1" effort="10" velocity="10"/></joint></robot>"#
        )
    };
    let load = |text: &str| RobotDescription::from_str_with_base(text, "drop.urdf", &dir).unwrap();
    let mesh = load(&slider(r#"<mesh filename="cube.obj" scale="1 1 0.5"/>"#));
    let Shape::ConvexHull { points } = &mesh.links[1].collisions[0].shape else {
        panic!("{:?}", mesh.links[1].collisions)
    };
    assert_eq!(points.len(), 8, "{points:?}");
    let volume = mesh.links[1].collisions[0].shape.volume();
    assert!((volume - 0.004).abs() < 1e-9, "{volume}");
    let boxed = load(&slider(r#"<box size="0.2 0.2 0.1"/>"#));
    let rest = |d: RobotDescription| {
        let surroundings = Surroundings {
            objects: vec![],
            statics: vec![ground()],
            ..Default::default()
        };
        let mut sim =
            Simulation::with_surroundings(d, surroundings, params([0.0, 0.0, -9.81])).unwrap();
        for _ in 0..200 {
            sim.step(&[0.0]).unwrap();
        }
        0.3 + sim.q()[0]
    };
    let (hull_z, box_z) = (rest(mesh), rest(boxed));
    assert!(
        (hull_z - 0.05).abs() < 1e-3 && (hull_z - box_z).abs() < 1e-4,
        "the hull rests at {hull_z} m, the box at {box_z} m (half height 0.05)"
    );

    let stl = load(&slider(
        r#"<mesh filename="tetra.stl" scale="0.001 0.001 0.001"/>"#,
    ));
    let Shape::ConvexHull { points } = &stl.links[1].collisions[0].shape else {
        panic!("{:?}", stl.links[1].collisions)
    };
    assert_eq!(points.len(), 4);
    assert!(points.iter().flatten().all(|v| *v <= 0.001 + 1e-9));

    for (file, why) in [("missing.obj", "cannot read"), ("cube.dae", ".dae meshes")] {
        let d = load(&slider(&format!(r#"<mesh filename="{file}"/>"#)));
        assert!(d.links[1].collisions.is_empty());
        assert!(
            d.warnings
                .iter()
                .any(|w| w.contains("block") && w.contains(file) && w.contains(why)),
            "{file}: {:?}",
            d.warnings
        );
    }
}
