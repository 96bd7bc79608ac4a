//! COLLADA import: RiggedSimple's `.dae` and its `.glb` twin (made from it by COLLADA2GLTF) pose
//! alike; LibraryAnimationClips shows its named clips; every command takes a `.dae`.

mod common;
use common::*;
use glam::Vec3;
use marrow::evaluate::{cpu_pose, PoseReport};

fn load(relative: &str) -> marrow::model::Model {
    marrow::import::load(&asset(relative)).unwrap_or_else(|e| panic!("{e}"))
}

fn joint_world(report: &PoseReport, name: &str) -> Vec3 {
    let node = report
        .nodes
        .iter()
        .find(|n| n.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no node {name}"));
    Vec3::new(node.world[12], node.world[13], node.world[14])
}

fn positions(report: &PoseReport) -> Vec<Vec3> {
    report
        .meshes
        .iter()
        .flat_map(|m| m.positions.iter().map(|p| Vec3::from(*p)))
        .collect()
}

/// The largest distance from a point of either set to the nearest point of the other.
fn hausdorff(a: &[Vec3], b: &[Vec3]) -> f32 {
    let one_way = |a: &[Vec3], b: &[Vec3]| {
        a.iter()
            .map(|p| b.iter().map(|q| p.distance(*q)).fold(f32::MAX, f32::min))
            .fold(0.0, f32::max)
    };
    one_way(a, b).max(one_way(b, a))
}

#[test]
fn rigged_simple_dae_poses_like_its_glb() {
    let dae = load("RiggedSimple/COLLADA/riggedSimple.dae");
    let glb = load("RiggedSimple/glTF-Binary/RiggedSimple.glb");
    // The seed's material model: diffuse, ambient and emission colours.
    let m = &dae.materials[0];
    assert!(m
        .base_color
        .abs_diff_eq(glam::Vec4::new(0.2796354, 0.64, 0.2109439, 1.0), 1e-6));
    assert_eq!((m.ambient, m.emissive), (Some(Vec3::ZERO), Vec3::ZERO));
    assert!(m.base_color.abs_diff_eq(glb.materials[0].base_color, 1e-6));
    let rest = positions(&cpu_pose(&glb, None, 0.0));
    let (lo, hi) = rest
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(a, b), &p| (a.min(p), b.max(p)));
    let size = (hi - lo).length();
    let mut worst = (0.0f32, 0.0f32);
    // The two files differ in one place: the .glb's Armature node is turned -90° about the
    // file's up axis (Z), this revision of the .dae's is not (its rotationZ is 0; LICENSES.md
    // notes the glb's history). Everything below the Armature is the same model, so the .dae's
    // results are compared after that turn (about Y once Z-up is converted).
    let armature = |m: &marrow::model::Model| {
        let i = m
            .nodes
            .iter()
            .position(|n| n.name.as_deref() == Some("Armature"))
            .unwrap();
        m.skeleton.rest[i].rotation
    };
    let quarter = -std::f32::consts::FRAC_PI_2;
    let same = |a: glam::Quat, b: glam::Quat| a.dot(b).abs() > 1.0 - 1e-6;
    assert!(same(armature(&glb), glam::Quat::from_rotation_z(quarter)));
    assert!(same(armature(&dae), glam::Quat::IDENTITY));
    let turn = glam::Quat::from_rotation_y(quarter);
    // The keys, and times between them.
    for t in [0.0, 0.04166662, 0.5, 1.041667, 1.3, 1.6, 2.083333, 2.5] {
        let (a, b) = (cpu_pose(&dae, Some(0), t), cpu_pose(&glb, Some(0), t));
        for joint in ["Bone", "Bone.001"] {
            let err = (turn * joint_world(&a, joint)).distance(joint_world(&b, joint)) / size;
            worst.0 = worst.0.max(err);
            assert!(err < 1e-3, "t {t}: {joint} is {err} of the size apart");
        }
        let turned: Vec<Vec3> = positions(&a).iter().map(|p| turn * *p).collect();
        let err = hausdorff(&turned, &positions(&b)) / size;
        worst.1 = worst.1.max(err);
        assert!(
            err < 1e-3,
            "t {t}: skinned surfaces are {err} of the size apart"
        );
    }
    eprintln!(
        "RiggedSimple .dae against .glb: joints within {:.1e}, skinned vertices within {:.1e} of the size",
        worst.0, worst.1
    );
}

#[test]
fn library_animation_clips_are_separate_clips() {
    let model = load("LibraryAnimationClips/COLLADA/library_animation_clips.dae");
    let names: Vec<Option<&str>> = model.clips.iter().map(|c| c.name()).collect();
    assert_eq!(names, [Some("bend"), Some("turn")]);
    // The two clips move the bones differently.
    let bend = cpu_pose(&model, Some(0), 0.5);
    let turn = cpu_pose(&model, Some(1), 0.5);
    let moved = hausdorff(&positions(&bend), &positions(&turn));
    assert!(moved > 0.01, "{moved}");
    let o = marrow(&[
        "inspect",
        asset("LibraryAnimationClips/COLLADA/library_animation_clips.dae")
            .to_str()
            .unwrap(),
    ]);
    assert!(o.status.success());
    let text = stdout(&o);
    assert!(text.contains("bend") && text.contains("turn"), "{text}");
}

#[test]
fn every_command_takes_a_dae() {
    let dae = asset("RiggedSimple/COLLADA/riggedSimple.dae");
    let dae = dae.to_str().unwrap();
    let dir = scratch("collada_commands");
    let out = dir.join("frames");
    for args in [
        vec!["inspect", dae, "--json"],
        vec!["pose", dae, "--time", "1.0"],
        vec!["pose", dae, "--time", "1.0", "--gpu"],
        vec![
            "capture",
            dae,
            "--frames",
            "3",
            "--size",
            "160x120",
            "--out",
            out.to_str().unwrap(),
        ],
        vec![
            "bench",
            dae,
            "--instances",
            "2",
            "--frames",
            "2",
            "--warmup",
            "1",
            "--size",
            "160x120",
        ],
    ] {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_marrow"))
            .args(&args)
            .env("MARROW_VALIDATION", "1")
            .output()
            .unwrap();
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    }
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 3);
}

/// Broken `.dae` files: one line naming the file and the element, exit 1, no panic, for
/// `inspect`, `pose` and `capture`.
#[test]
fn malformed_dae_files_are_refused_in_one_line() {
    let good = std::fs::read_to_string(asset("RiggedSimple/COLLADA/riggedSimple.dae")).unwrap();
    let dir = scratch("collada_malformed");
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "truncated",
            good[..good.len() / 2].to_string(),
            "not well-formed XML",
        ),
        // The XML error quotes the character it did not expect: a newline, kept on one line.
        (
            "newline in the error",
            good.replacen("<up_axis>", "<up_axis/\n", 1),
            "expected '>' not '\\n'",
        ),
        (
            "not collada",
            "<?xml version=\"1.0\"?><scene/>".into(),
            "not a COLLADA file",
        ),
        (
            "missing source",
            good.replace("source=\"#Cylinder-mesh-normals\"", "source=\"#nowhere\""),
            "'#nowhere' names no element",
        ),
        (
            "short float array",
            good.replace("count=\"96\" stride=\"3\"", "count=\"960\" stride=\"3\""),
            "need more than",
        ),
        (
            "vcount mismatch",
            good.replace(
                "<vertex_weights count=\"96\">",
                "<vertex_weights count=\"95\">",
            ),
            "vcount has 96 entries for 95 vertices",
        ),
        (
            "missing joint",
            good.replace(">Bone Bone_001</Name_array>", ">Bone Tail</Name_array>"),
            "joint 'Tail' names no node",
        ),
        (
            "channel to nowhere",
            good.replace("target=\"Bone/transform\"", "target=\"Nobody/transform\""),
            "names no node",
        ),
        (
            "not a number",
            good.replacen("4.575077", "4.5x", 1),
            "'4.5x' is not a finite number",
        ),
        (
            "unsupported element",
            good.replace("<polylist ", "<tristrips ")
                .replace("</polylist>", "</tristrips>"),
            "<tristrips> is not supported",
        ),
        (
            "index beyond the accessor's count",
            good.replace(
                "source=\"#Cylinder-mesh-normals-array\" count=\"96\"",
                "source=\"#Cylinder-mesh-normals-array\" count=\"10\"",
            ),
            "(it has 10)",
        ),
        (
            "key times as names",
            good.replacen(
                "<float_array id=\"Armature_Bone_pose_matrix-input-array\" count=\"3\">0.04166662 1.041667 2.083333</float_array>",
                "<Name_array id=\"Armature_Bone_pose_matrix-input-array\" count=\"3\">a b c</Name_array>",
                1,
            ),
            "needs a float_array",
        ),
        (
            "huge offset",
            good.replace(
                "source=\"#Cylinder-mesh-normals\" offset=\"1\"",
                "source=\"#Cylinder-mesh-normals\" offset=\"18446744073709551615\"",
            ),
            "is not below 64",
        ),
        (
            "no joints",
            good.replace(
                "count=\"2\">Bone Bone_001</Name_array>",
                "count=\"0\"></Name_array>",
            )
            .replace(
                "source=\"#Armature_Cylinder-skin-joints-array\" count=\"2\"",
                "source=\"#Armature_Cylinder-skin-joints-array\" count=\"0\"",
            ),
            "0 joints",
        ),
        (
            "interpolation",
            good.replacen("LINEAR LINEAR LINEAR", "LINEAR HERMITE LINEAR", 1),
            "interpolation HERMITE is not supported",
        ),
    ];
    for (name, text, problem) in cases {
        let path = dir.join(format!("{}.dae", name.replace(' ', "_")));
        std::fs::write(&path, text).unwrap();
        let file = path.file_name().unwrap().to_str().unwrap().to_string();
        let p = path.to_str().unwrap();
        let out = dir.join("frames");
        for args in [
            vec!["inspect", p],
            vec!["pose", p, "--time", "0.5"],
            vec![
                "capture",
                p,
                "--frames",
                "1",
                "--out",
                out.to_str().unwrap(),
            ],
        ] {
            let started = std::time::Instant::now();
            let o = marrow(&args);
            assert_one_line_error(&o, 1, &file, problem);
            assert!(
                started.elapsed().as_secs() < 2,
                "{name}: {args:?} took too long"
            );
        }
    }
}

/// A vertex with more than eight influences keeps the eight largest, renormalised, and
/// `inspect` says so.
#[test]
fn more_than_eight_influences_are_trimmed_and_reported() {
    let good = std::fs::read_to_string(asset("RiggedSimple/COLLADA/riggedSimple.dae")).unwrap();
    // Vertex 0: ten influences (joint 1 twice at weight 1, then joint 0 eight times at 0.5).
    let weights_open = "<vcount>1 ";
    assert!(good.contains(weights_open));
    let v_open = "<v>1 0 ";
    assert!(good.contains(v_open));
    let extra: String = std::iter::once("1 0 ".to_string())
        .chain((0..8).map(|_| "0 65 ".to_string()))
        .collect();
    let text = good.replacen(weights_open, "<vcount>10 ", 1).replacen(
        v_open,
        &format!("<v>1 0 {extra}"),
        1,
    );
    let dir = scratch("collada_influences");
    let path = dir.join("ten.dae");
    std::fs::write(&path, text).unwrap();
    let model = marrow::import::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(model.notes.len(), 1, "{:?}", model.notes);
    assert!(model.notes[0].contains("1 vertices had more than 8 influences"));
    let o = marrow(&["inspect", path.to_str().unwrap()]);
    assert!(
        stdout(&o).contains("more than 8 influences"),
        "{}",
        stdout(&o)
    );
    let prim = &model.meshes[0].primitives[0];
    let sums: Vec<f32> = (0..prim.vertex_count())
        .map(|v| prim.influences.iter().flat_map(|s| s.weights[v]).sum())
        .collect();
    assert!(sums.iter().all(|s| (s - 1.0).abs() < 1e-5));
    assert_eq!(prim.influences.len(), 2);
}

/// A hand-written file: Z up in centimetres, a node whose `rotateZ.ANGLE` has BEZIER keys and
/// whose `location.X` has STEP keys; its poses at chosen times, computed by hand.
#[test]
fn bezier_step_units_and_up_axis() {
    let dae = r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="centimeter" meter="0.01"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="tri">
      <mesh>
        <source id="p">
          <float_array id="pa" count="9">0 0 0 10 0 0 0 10 0</float_array>
          <technique_common><accessor source="#pa" count="3" stride="3"/></technique_common>
        </source>
        <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
        <triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p></triangles>
      </mesh>
    </geometry>
  </library_geometries>
  <library_animations>
    <animation id="spin">
      <source id="t"><float_array id="ta" count="2">0 1</float_array>
        <technique_common><accessor source="#ta" count="2" stride="1"/></technique_common></source>
      <source id="a"><float_array id="aa" count="2">0 90</float_array>
        <technique_common><accessor source="#aa" count="2" stride="1"/></technique_common></source>
      <source id="i"><Name_array id="ia" count="2">BEZIER BEZIER</Name_array>
        <technique_common><accessor source="#ia" count="2" stride="1"/></technique_common></source>
      <source id="in"><float_array id="ina" count="4">-0.333 -60 0.9 90</float_array>
        <technique_common><accessor source="#ina" count="2" stride="2"/></technique_common></source>
      <source id="out"><float_array id="outa" count="4">0.1 60 1.333 90</float_array>
        <technique_common><accessor source="#outa" count="2" stride="2"/></technique_common></source>
      <sampler id="s">
        <input semantic="INPUT" source="#t"/><input semantic="OUTPUT" source="#a"/>
        <input semantic="INTERPOLATION" source="#i"/>
        <input semantic="IN_TANGENT" source="#in"/><input semantic="OUT_TANGENT" source="#out"/>
      </sampler>
      <channel source="#s" target="box/rotZ.ANGLE"/>
    </animation>
    <animation id="hop">
      <source id="t2"><float_array id="t2a" count="2">0 0.5</float_array>
        <technique_common><accessor source="#t2a" count="2" stride="1"/></technique_common></source>
      <source id="x"><float_array id="xa" count="2">0 200</float_array>
        <technique_common><accessor source="#xa" count="2" stride="1"/></technique_common></source>
      <source id="i2"><Name_array id="i2a" count="2">STEP STEP</Name_array>
        <technique_common><accessor source="#i2a" count="2" stride="1"/></technique_common></source>
      <sampler id="s2">
        <input semantic="INPUT" source="#t2"/><input semantic="OUTPUT" source="#x"/>
        <input semantic="INTERPOLATION" source="#i2"/>
      </sampler>
      <channel source="#s2" target="box/location.X"/>
    </animation>
    <animation id="roll">
      <source id="t3"><float_array id="t3a" count="2">0 1</float_array>
        <technique_common><accessor source="#t3a" count="2" stride="1"/></technique_common></source>
      <source id="r3"><float_array id="r3a" count="2">0 360</float_array>
        <technique_common><accessor source="#r3a" count="2" stride="1"/></technique_common></source>
      <sampler id="s3"><input semantic="INPUT" source="#t3"/><input semantic="OUTPUT" source="#r3"/></sampler>
      <channel source="#s3" target="wheel/spin.ANGLE"/>
    </animation>
  </library_animations>
  <library_visual_scenes>
    <visual_scene id="scene">
      <node id="box" name="box">
        <translate sid="location">0 0 100</translate>
        <rotate sid="rotZ">0 0 1 0</rotate>
        <instance_geometry url="#tri"/>
      </node>
      <node id="wheel" name="wheel">
        <rotate sid="spin">0 0 1 0</rotate>
        <instance_geometry url="#tri"/>
      </node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>"##;
    let dir = scratch("collada_curves");
    let path = dir.join("curves.dae");
    std::fs::write(&path, dae).unwrap();
    let model = marrow::import::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(model.clips.len(), 1);
    // The Bézier from (0, 0) through (0.1, 60) and (0.9, 90) to (1, 90), solved for t = 0.25.
    let bezier = |t: f32| {
        let p = [(0.0f32, 0.0f32), (0.1, 60.0), (0.9, 90.0), (1.0, 90.0)];
        let at = |s: f32| {
            let r = 1.0 - s;
            let w = [r * r * r, 3.0 * r * r * s, 3.0 * r * s * s, s * s * s];
            (0..4).fold((0.0, 0.0), |(x, y), k| {
                (x + w[k] * p[k].0, y + w[k] * p[k].1)
            })
        };
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if at(mid).0 < t {
                lo = mid
            } else {
                hi = mid
            }
        }
        at(0.5 * (lo + hi)).1
    };
    // 0.45 lies between samples: the STEP key still holds there.
    for (t, x_cm) in [
        (0.0, 0.0),
        (0.25, 0.0),
        (0.45, 0.0),
        (0.5, 200.0),
        (0.75, 200.0),
        (1.0, 200.0),
    ] {
        let report = cpu_pose(&model, Some(0), t);
        let node = report
            .nodes
            .iter()
            .find(|n| n.name.as_deref() == Some("box"))
            .unwrap();
        let world = glam::Mat4::from_cols_slice(&node.world);
        // Centimetres to metres, Z up to Y up: (x, y, z) -> (x, z, -y) / 100.
        let origin = world.transform_point3(Vec3::ZERO);
        assert!(
            origin.abs_diff_eq(Vec3::new(x_cm / 100.0, 1.0, 0.0), 1e-5),
            "t {t}: {origin}"
        );
        // The file's X axis turns about its Z axis (world Y) by the curve's angle.
        let x_axis = world.transform_vector3(Vec3::X).normalize();
        let angle = x_axis.z.atan2(x_axis.x).to_degrees();
        let expected = bezier(t);
        assert!(
            (-angle - expected).abs() < 1.0,
            "t {t}: turned {} degrees, the curve says {expected}",
            -angle
        );
        // A whole turn in one LINEAR interval: a quarter of it a quarter of the way.
        let wheel = report
            .nodes
            .iter()
            .find(|n| n.name.as_deref() == Some("wheel"))
            .unwrap();
        let x_axis = glam::Mat4::from_cols_slice(&wheel.world)
            .transform_vector3(Vec3::X)
            .normalize();
        let turned = (-x_axis.z.atan2(x_axis.x).to_degrees()).rem_euclid(360.0);
        let expected = (360.0 * t).rem_euclid(360.0);
        let gap = (turned - expected).abs();
        assert!(
            gap.min(360.0 - gap) < 0.5,
            "t {t}: the wheel is at {turned}, not {expected}"
        );
    }
}

/// Joint -1 binds a vertex to the bind shape alone: it stays put while the bones move.
#[test]
fn joint_minus_one_holds_the_bind_shape() {
    let good = std::fs::read_to_string(asset("RiggedSimple/COLLADA/riggedSimple.dae")).unwrap();
    // Vertex 0's one influence (joint 1) becomes the bind shape's.
    let text = good.replacen("<v>1 0 ", "<v>-1 0 ", 1);
    let dir = scratch("collada_minus_one");
    let path = dir.join("bind_shape.dae");
    std::fs::write(&path, text).unwrap();
    let model = marrow::import::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(model.skins[0].joints.len(), 3, "a joint for the bind shape");
    let original = load("RiggedSimple/COLLADA/riggedSimple.dae");
    let rest = positions(&cpu_pose(&model, None, 0.0));
    let rest_original = positions(&cpu_pose(&original, None, 0.0));
    let bent = positions(&cpu_pose(&model, Some(0), 1.04));
    let bent_original = positions(&cpu_pose(&original, Some(0), 1.04));
    // The vertices made from position 0 keep their rest place; the others bend as before.
    let prim = &model.meshes[0].primitives[0];
    let mut held = 0;
    for (i, p) in prim.positions.iter().enumerate() {
        let from_zero = (*p - glam::Vec3::new(0.0, -0.4500797, 4.575077)).length() < 1e-6;
        if from_zero {
            assert!(bent[i].distance(rest[i]) < 1e-5, "vertex {i} moved");
            held += 1;
        } else {
            assert!(bent[i].distance(bent_original[i]) < 1e-5, "vertex {i}");
        }
        assert!(rest[i].distance(rest_original[i]) < 1e-5);
    }
    assert!(held > 0);
}
