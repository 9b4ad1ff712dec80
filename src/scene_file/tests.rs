//! The scene reader: every shipped scene reads and builds, keys land where they should, the
//! closed sets are spelled the same in scene files and on the command line, and bad files are
//! errors naming the file and the key.

use std::path::{Path, PathBuf};

use super::*;
use crate::density::Lookup;
use crate::free_path::{FirstFlight, FreePathModel};
use crate::geometry::Vec3;
use crate::integrator::{IntegratorKind, StopCondition};
use crate::majorant::{MajorantKind, MajorantSpec};
use crate::phase::PhaseFunction;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A small scene over a constant medium; tests edit it by substitution.
const SMALL: &str = r#"
[render]
spp = 3
[camera]
type = "orthographic"
origin = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
view_width = 2.0
width = 6
height = 4
[medium]
box_min = [-1.0, -1.0, -1.0]
box_max = [1.0, 1.0, 1.0]
albedo = [0.5, 0.6, 0.7]
[medium.density]
type = "constant"
value = 2.0
[light]
type = "constant"
radiance = 1.0
"#;

fn parse_small(text: &str) -> Result<LoadedScene, SceneFileError> {
    let file = parse(text, "small.toml")?;
    SceneDoc { file, dir: PathBuf::from("."), name: "small.toml".into() }.build()
}

fn error_text(e: &SceneFileError) -> String {
    let mut text = e.to_string();
    let mut source = std::error::Error::source(e);
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}

#[test]
fn every_shipped_scene_and_the_default_read_and_build() {
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(root().join("scenes"))
        .expect("scenes/ exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 4, "expected the shipped scenes, found {scenes:?}");
    for path in &scenes {
        let mut doc = read(Some(path)).unwrap_or_else(|e| panic!("{}: {}", path.display(), error_text(&e)));
        // Keep the build cheap: the noise grids are the expensive part.
        if let DensitySection::Noise { res, .. } = &mut doc.file.medium[0].density {
            *res = Resolution::Cube(8);
        }
        // A vdb scene's file is generated (tools/make_cloud.py), not shipped: its medium keys are
        // built over a small tree here, and the rest of the scene over a constant stand-in.
        if let DensitySection::Vdb { transform, dense, .. } = &doc.file.medium[0].density {
            let (field, _) =
                doc.file.medium[0].vdb_from_tree(&small_tree(), transform.as_ref(), *dense).unwrap();
            assert!(field.tau_max() > 0.0);
            doc.file.medium[0].density = DensitySection::Constant { value: 1.0 };
            doc.file.medium[0].box_min = Some(field.bounds().min.into());
            doc.file.medium[0].box_max = Some(field.bounds().max.into());
        }
        // So is a vdb emission's (tools/make_fire.py): a constant stands in for it.
        if let Some(e) = &mut doc.file.medium[0].emission
            && e.path.as_deref().is_some_and(|p| p.ends_with(".vdb"))
        {
            e.path = None;
            e.radiance = Some(super::format::ScalarOrRgb::Scalar(1.0));
        }
        let loaded = doc.build().unwrap_or_else(|e| panic!("{}: {}", path.display(), error_text(&e)));
        let m = &loaded.scene.media[0].tracked.flights;
        match m.auto_choice() {
            Some(choice) => {
                assert_eq!(doc.file.medium[0].majorant.structure, MajorantKind::Auto);
                assert_eq!(m.majorant().kind(), choice.spec.kind);
            }
            None => assert_eq!(m.majorant().kind(), doc.file.medium[0].majorant.structure),
        }
    }
    // The built-in default is scenes/default.toml, byte for byte.
    let builtin = read(None).unwrap();
    let shipped = read(Some(&root().join("scenes/default.toml"))).unwrap();
    assert_eq!(format!("{:?}", builtin.file), format!("{:?}", shipped.file));
    assert_eq!(builtin.name, "the built-in default scene");
}

#[test]
fn defaults_and_keys_land_where_they_should() {
    let loaded = parse_small(SMALL).unwrap();
    let m = &loaded.scene.media[0].tracked.flights;
    assert_eq!(m.model(), FreePathModel::Gamma2);
    assert_eq!(m.first_flight(), FirstFlight::Reciprocal);
    // `auto` by default: a constant medium needs no partition.
    let choice = m.auto_choice().expect("auto is the default structure");
    assert_eq!(m.majorant().kind(), choice.spec.kind);
    // `auto` thins in two stages and ratio-tracks shadow rays residually unless told otherwise.
    assert!(m.tracking().two_stage && m.tracking().residual);
    assert_eq!(loaded.scene.media[0].phase, PhaseFunction::Isotropic);
    assert_eq!(loaded.settings.stop, StopCondition::Spp(3));
    assert_eq!(loaded.settings.integrator, IntegratorKind::VolPath);
    assert_eq!(loaded.output, PathBuf::from("kiri.exr"));
    assert_eq!(loaded.scene.media[0].albedo, crate::color::Rgb::new(0.5, 0.6, 0.7));

    let text = SMALL.replacen(
        "[medium.density]",
        "first_flight = \"origin\"\nlookup = \"nearest\"\n[medium.density]",
        1,
    );
    let text = text.replacen(
        "[light]",
        "[medium.model]\ntype = \"davis\"\na = 3\n\
         [medium.phase]\ntype = \"hg\"\ng = 0.25\n\
         [medium.majorant]\nstructure = \"grid-b-direct\"\nres = [2, 3, 4]\n\
         [medium.tracking]\ntwo_stage = true\n[light]",
        1,
    );
    let text = text.replacen("[render]\nspp = 3", "[render]\ntime_limit = 2.5\nintegrator = \"analog\"", 1);
    let file = parse(&text, "t").unwrap();
    assert_eq!(file.medium[0].lookup, Lookup::Nearest);
    assert_eq!(
        file.medium[0].majorant_spec(),
        MajorantSpec::new(MajorantKind::GridBDirect).with_res([2, 3, 4])
    );
    let loaded = parse_small(&text).unwrap();
    let m = &loaded.scene.media[0].tracked.flights;
    assert_eq!(m.model(), FreePathModel::Davis { a: 3.0 });
    assert_eq!(m.first_flight(), FirstFlight::Origin);
    assert!(m.tracking().two_stage);
    assert_eq!(loaded.scene.media[0].phase, PhaseFunction::HenyeyGreenstein { g: 0.25 });
    assert_eq!(loaded.settings.integrator, IntegratorKind::Analog);
    assert_eq!(loaded.settings.stop, StopCondition::TimeLimit { seconds: 2.5, max_spp: u32::MAX });
    // davis without a shape takes the documented default.
    let text = SMALL.replacen("[medium.density]", "first_flight = \"entry\"\n[medium.density]", 1);
    let text = text.replacen("[light]", "[medium.model]\ntype = \"davis\"\n[light]", 1);
    assert_eq!(
        parse_small(&text).unwrap().scene.media[0].tracked.flights.model(),
        FreePathModel::Davis { a: 2.0 }
    );
}

#[test]
fn bad_scenes_name_the_file_and_the_key() {
    let cases = [
        ("value = 2.0", "value = -2.0", vec!["small.toml", "[medium.density]", "non-negative"]),
        ("albedo = [0.5, 0.6, 0.7]", "albedo = 2.0", vec!["[medium] albedo", "[0, 1]"]),
        ("width = 6", "width = 0", vec!["[camera]", "image size"]),
        ("spp = 3", "spp = 0", vec!["[render] spp"]),
        ("spp = 3", "time_limit = -1.0", vec!["[render] time_limit"]),
        ("radiance = 1.0", "radiance = -1.0", vec!["[light] radiance"]),
        (
            "box_max = [1.0, 1.0, 1.0]",
            "box_max = [1.0, -1.0, 1.0]",
            vec!["box_min/box_max", "positive extent"],
        ),
        ("[light]", "[medium.phase]\ntype = \"hg\"\ng = 1.0\n[light]", vec!["[medium.phase]", "asymmetry"]),
        (
            "[light]",
            "[medium.model]\ntype = \"davis\"\na = 0.5\n[light]",
            vec!["[medium]", "reciprocal first flight"],
        ),
        (
            "[light]",
            "[medium.majorant]\nstructure = \"grid-a\"\nres = 0\n[light]",
            vec!["[medium]", "resolution"],
        ),
        ("[light]", "[medium.majorant]\nstructure = \"octree\"\n[light]", vec!["small.toml", "octree"]),
        ("[medium.density]", "lookup = \"cubic\"\n[medium.density]", vec!["cubic", "nearest"]),
        ("[medium.density]", "first_flight = \"camera\"\n[medium.density]", vec!["camera", "reciprocal"]),
        ("[light]", "[medium.model]\ntype = \"gamma3\"\n[light]", vec!["gamma3"]),
        ("spp = 3", "spp = 3\nintegrator = \"bdpt\"", vec!["bdpt", "volpath"]),
        // Two-stage thinning is a tracking option, not a majorant key.
        ("[light]", "[medium.majorant]\ntwo_stage = true\n[light]", vec!["two_stage"]),
        ("[light]", "[medium.tracking]\ntwo_stages = true\n[light]", vec!["two_stages"]),
        // A key that only another variant takes is an error, not silently dropped.
        ("[light]", "[medium.model]\ntype = \"gamma2\"\na = 3\n[light]", vec!["unknown key `a`", "gamma2"]),
        ("[light]", "[medium.phase]\ntype = \"isotropic\"\ng = 0.3\n[light]", vec!["unknown key `g`"]),
    ];
    for (from, to, needles) in cases {
        assert!(SMALL.contains(from), "{from}");
        let text = SMALL.replacen(from, to, 1);
        let err = error_text(&parse_small(&text).expect_err(to));
        for n in needles {
            assert!(err.contains(n), "{to}: expected '{n}' in: {err}");
        }
    }
    let missing = root().join("no-such-scene.toml");
    let err = error_text(&read(Some(&missing)).unwrap_err());
    assert!(err.contains("cannot read scene file") && err.contains("no-such-scene.toml"), "{err}");
}

/// Two active leaves of a ramp: index box x 0 ..= 15, y and z 0 ..= 7.
fn small_tree() -> crate::density::VoxelTree {
    use crate::density::{Leaf, VoxelTree};
    let leaf = |x: i32| Leaf {
        origin: glam::IVec3::new(x, 0, 0),
        values: Box::new(std::array::from_fn(|i| (i % 7) as f32 * 0.25)),
        active: [u64::MAX; 8],
    };
    VoxelTree {
        name: "density".into(),
        background: 0.0,
        leaves: vec![leaf(0), leaf(8)],
        tiles: vec![],
        index_to_world: glam::DAffine3::from_scale(glam::DVec3::splat(0.5)),
    }
}

/// SMALL with a vdb density (no box: it comes from the file) and `extra` keys in its section.
fn vdb_scene(extra: &str) -> String {
    SMALL.replacen("box_min = [-1.0, -1.0, -1.0]\nbox_max = [1.0, 1.0, 1.0]\n", "", 1).replacen(
        "type = \"constant\"\nvalue = 2.0",
        &format!("type = \"vdb\"\npath = \"cloud.vdb\"\n{extra}"),
        1,
    )
}

#[test]
fn vdb_media_sit_where_the_file_and_the_transform_put_them() {
    let file = parse(&vdb_scene(""), "t").unwrap();
    let DensitySection::Vdb { path, grid, transform, dense } = &file.medium[0].density else {
        panic!("not vdb")
    };
    assert_eq!(
        (path.as_path(), grid.as_str(), transform.is_none(), *dense),
        (Path::new("cloud.vdb"), "density", true, false)
    );
    // The file's transform alone: the active voxels (index −½ ..= 15½, 7½) at half a unit each.
    let (field, frame) = file.medium[0].vdb_from_tree(&small_tree(), None, false).unwrap();
    assert!(frame.is_none());
    assert_eq!(field.bounds(), crate::geometry::Aabb::new(Vec3::splat(-0.25), Vec3::new(7.75, 3.75, 3.75)));
    // Translated and scaled: still axis-aligned, no frame.
    let text =
        vdb_scene("grid = \"smoke\"\n[medium.density.transform]\ntranslate = [1.0, 0.0, 0.0]\nscale = 2.0");
    let file = parse(&text, "t").unwrap();
    let DensitySection::Vdb { grid, transform, .. } = &file.medium[0].density else { panic!("not vdb") };
    assert_eq!(grid, "smoke");
    let (field, frame) = file.medium[0].vdb_from_tree(&small_tree(), transform.as_ref(), false).unwrap();
    assert!(frame.is_none());
    assert_eq!(
        field.bounds(),
        crate::geometry::Aabb::new(Vec3::new(0.5, -0.5, -0.5), Vec3::new(16.5, 7.5, 7.5))
    );
    // Rotated: its own frame, the box in world units there; densified, the same box.
    let text = vdb_scene(
        "dense = true\n[medium.density.transform]\nrotate = { axis = [0.0, 1.0, 1.0], degrees = 30.0 }",
    );
    let file = parse(&text, "t").unwrap();
    let DensitySection::Vdb { transform, dense, .. } = &file.medium[0].density else { panic!("not vdb") };
    assert!(*dense);
    let (field, frame) = file.medium[0].vdb_from_tree(&small_tree(), transform.as_ref(), *dense).unwrap();
    assert!(frame.is_some());
    assert!(matches!(field.source(), crate::density::field::DensitySource::Grid { .. }));
    assert!((field.bounds().extent() - Vec3::new(8.0, 4.0, 4.0)).abs().max_element() < 1e-5);
}

#[test]
fn bad_vdb_scenes_name_the_key() {
    let cases = [
        (
            vdb_scene("").replacen("[medium]", "[medium]\nbox_min = [0.0, 0.0, 0.0]", 1),
            vec!["box_min/box_max", "drop"],
        ),
        (SMALL.replacen("box_min = [-1.0, -1.0, -1.0]\n", "", 1), vec!["box_min/box_max", "required"]),
        (vdb_scene("[medium.density.transform]\nscale = 0.0"), vec!["[medium.density.transform]", "scale"]),
        (
            vdb_scene("[medium.density.transform]\nrotate = { axis = [0.0, 0.0, 0.0], degrees = 3.0 }"),
            vec!["[medium.density.transform]", "axis"],
        ),
        (vdb_scene("[medium.density.transform]\nshear = 1.0"), vec!["shear"]),
        (vdb_scene("[medium.density.transform]\nrotate = { axis = [0.0, 0.0, 1.0] }"), vec!["degrees"]),
        // The file is read relative to the scene file, and its absence names it.
        (vdb_scene(""), vec!["[medium.density]", "cloud.vdb"]),
    ];
    for (text, needles) in cases {
        let err = error_text(&parse_small(&text).expect_err(&text));
        for n in needles {
            assert!(err.contains(n), "{text}: expected '{n}' in: {err}");
        }
    }
}

#[test]
fn resolutions_parse_as_the_command_line_writes_them() {
    assert_eq!(Resolution::parse("16"), Ok([16; 3]));
    assert_eq!(Resolution::parse("8, 4,2"), Ok([8, 4, 2]));
    for bad in ["", "8,4", "a", "-1", "1,2,3,4"] {
        assert!(Resolution::parse(bad).is_err(), "{bad}");
    }
    assert_eq!(Resolution::parse("8,x,2").unwrap_err().to_string(), "'x' in '8,x,2' is not a whole number");
    assert_eq!(Resolution::parse("8,4").unwrap_err().to_string(), "expected N or NX,NY,NZ, got '8,4'");
}

#[test]
fn optical_depth_media_read_their_family_and_refuse_the_other_frameworks_keys() {
    let od = "[medium.density]";
    let with = |extra: &str| SMALL.replacen(od, &format!("framework = \"optical-depth\"\n{extra}{od}"), 1);
    let family = "[light]";
    let text =
        with("").replacen(family, "[medium.transmittance]\ntype = \"pulse\"\nnum_pulses = 3\n[light]", 1);
    let loaded = parse_small(&text).unwrap();
    let m = &loaded.scene.media[0].tracked;
    let expected = crate::free_path::Family::Pulse { min: 0.0, max: 1.0, num_pulses: 3 };
    assert_eq!(m.flights.family(), Some(&expected));
    assert_eq!(m.shadow.family(), Some(&expected), "shadow rays use the family too");
    // The default framework keeps the seed's medium, without a family.
    assert_eq!(parse_small(SMALL).unwrap().scene.media[0].tracked.flights.family(), None);

    let cases = [
        (with(""), vec!["[medium.transmittance]", "needs a family"]),
        (
            SMALL.replacen(family, "[medium.transmittance]\ntype = \"erlang\"\n[light]", 1),
            vec!["[medium.transmittance]", "optical-depth"],
        ),
        (
            with("").replacen(family, "[medium.transmittance]\ntype = \"erlang\"\nrate = -1\n[light]", 1),
            vec!["[medium.transmittance]", "rate", "> 0"],
        ),
        (
            with("").replacen(family, "[medium.transmittance]\ntype = \"exponential\"\nrate = 2\n[light]", 1),
            vec!["unknown key `rate`"],
        ),
        (
            with("first_flight = \"entry\"\n").replacen(
                family,
                "[medium.transmittance]\ntype = \"davis\"\n[light]",
                1,
            ),
            vec!["first_flight"],
        ),
    ];
    for (text, needles) in cases {
        let err = error_text(&parse_small(&text).expect_err(&text));
        for n in needles {
            assert!(err.contains(n), "expected '{n}' in: {err}\n{text}");
        }
    }
    // A trilinear grid is integrated exactly under the optical-depth framework: it loads.
    let trilinear = with("lookup = \"trilinear\"\n")
        .replacen("type = \"constant\"\nvalue = 2.0", "type = \"noise\"\nK = 1.0\nE = 1.0\nres = 4", 1)
        .replacen(family, "[medium.transmittance]\ntype = \"davis\"\n[light]", 1);
    assert!(trilinear.contains("type = \"noise\""), "{trilinear}");
    let loaded = parse_small(&trilinear).unwrap_or_else(|e| panic!("{e}\n{trilinear}"));
    assert_eq!(loaded.scene.media[0].tracked.flights.family().map(|f| f.name()), Some("davis"));
}
