//! From a scene file's world keys to the [`Scene`]: materials by name, media resolved over
//! their boxes, shapes placed (meshes read once per file and instanced), emitters, lights, and
//! the media's nesting checked. A medium no shape bounds gets its own box as an index-matched
//! boundary (vacuum outside): that is what a scene without surfaces (`[medium]`) is.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use glam::{DAffine3, DMat4, DQuat, DVec3};

use crate::camera::Camera;
use crate::color::Rgb;
use crate::geometry::{Aabb, Vec3};
use crate::integrator::RenderSettings;
use crate::integrator::pilots::world_pilots;
use crate::light::Light;
use crate::majorant::{MajorantKind, MajorantSpec};
use crate::material::Material;
use crate::scene::{Scene, SceneLight, SceneMedium, Surface, box_shape, placed_bounds};
use crate::shape::{MeshReport, PlacedShape, Shape, Shapes, Transform, TriangleMesh, read_mesh};
use crate::tracking::{MediumPlan, Pilots};

use super::error::{AtKey, KeyError, range};
use super::format::{MediumSection, SceneFile};
use super::world::{GeometrySection, Rotations, ShapeSection, ShapeTransform};

/// Builds the world of a scene file.
pub(super) struct World;

impl World {
    pub(super) fn build(
        file: &SceneFile,
        dir: &Path,
        camera: &Camera,
        settings: &RenderSettings,
        warnings: &mut Vec<String>,
    ) -> Result<Scene, KeyError> {
        // Materials, by name.
        let mut materials: Vec<Material> = Vec::new();
        let mut material_index = HashMap::new();
        for m in &file.material {
            let key = format!("[[material]] '{}'", m.name);
            m.material.validate().at(key.clone())?;
            if material_index.insert(m.name.clone(), materials.len() as u32).is_some() {
                return Err(range(key, "two materials have this name".into()));
            }
            materials.push(m.material.clone());
        }

        // Medium names first: shapes refer to them, and a medium's box may come from its shapes.
        let names: Vec<String> =
            file.medium.iter().map(|m| m.name.clone().unwrap_or_else(|| "medium".into())).collect();
        let mut medium_index = HashMap::new();
        for (i, n) in names.iter().enumerate() {
            if medium_index.insert(n.clone(), i as u32).is_some() {
                return Err(range(format!("[[medium]] '{n}'"), "two media have this name".into()));
            }
        }
        let medium_of = |key: &str, name: &Option<String>| -> Result<Option<u32>, KeyError> {
            match name {
                None => Ok(None),
                Some(n) => medium_index.get(n).copied().map(Some).ok_or_else(|| {
                    range(
                        key.to_string(),
                        format!("no [[medium]] is named '{n}' (known: {})", list_names(&names)),
                    )
                }),
            }
        };

        // Shapes.
        let mut meshes: HashMap<std::path::PathBuf, (Arc<TriangleMesh>, MeshReport)> = HashMap::new();
        let mut placed = Vec::new();
        let mut surfaces = Vec::new();
        let mut area_lights = Vec::new();
        for (i, s) in file.shape.iter().enumerate() {
            let key = format!("[[shape]] {}", i + 1);
            let shape = place(s, dir, &key, &mut meshes, warnings)?;
            let material = match &s.material {
                None => None,
                Some(n) => Some(*material_index.get(n).ok_or_else(|| {
                    range(
                        format!("{key} material"),
                        format!(
                            "no [[material]] is named '{n}' (known: {})",
                            list_names(file.material.iter().map(|m| &m.name))
                        ),
                    )
                })?),
            };
            let interior = medium_of(&format!("{key} interior"), &s.interior)?;
            let exterior = medium_of(&format!("{key} exterior"), &s.exterior)?;
            if let Some(e) = s.emission {
                let radiance = e.rgb();
                if !(radiance.is_finite() && radiance.cmpge(Rgb::ZERO).all() && radiance.max_element() > 0.0)
                {
                    return Err(range(
                        format!("{key} emission"),
                        format!(
                            "an emitter's radiance must be finite, non-negative and not all 0, got {radiance}"
                        ),
                    ));
                }
                if material.is_none() {
                    return Err(range(
                        format!("{key} emission"),
                        "an emitter needs a material (a boundary without one is not a surface)".into(),
                    ));
                }
                area_lights.push(SceneLight::Area {
                    shape: i as u32,
                    radiance,
                    two_sided: s.two_sided_emission,
                });
            }
            if (interior.is_some() || exterior.is_some())
                && let GeometrySection::Mesh { path } = &s.geometry
                && let Some((_, report)) = meshes.get(&dir.join(path))
            {
                let open = report.open_edges;
                if open > 0 {
                    warnings.push(format!(
                        "{key}: the mesh bounds a medium but is not closed ({open} open edges): paths may leak through"
                    ));
                }
            }
            surfaces.push(Surface { material, interior, exterior, emitter: None, pass_through: false });
            placed.push(shape);
        }

        // Media, each over its box: its own, or the box of the shapes that bound it. A medium
        // with `auto` is first tracked through a reference structure: its choice is priced on
        // the world's own paths, recorded once the world stands (below).
        let pinhole = camera.pinhole();
        let mut media = Vec::new();
        let mut sections = Vec::new();
        for (i, m) in file.medium.iter().enumerate() {
            let name = &names[i];
            let holders: Vec<&PlacedShape> = placed
                .iter()
                .zip(&surfaces)
                .filter(|(_, s)| s.interior == Some(i as u32) || s.exterior == Some(i as u32))
                .map(|(p, _)| p)
                .collect();
            let section = with_box_from(m, &holders, name)?;
            let key =
                if file.medium.single { "[medium]".to_string() } else { format!("[[medium]] '{name}'") };
            let albedo = section.albedo.rgb();
            if !(albedo.is_finite() && albedo.cmpge(Rgb::ZERO).all() && albedo.cmple(Rgb::ONE).all()) {
                return Err(range(
                    format!("{key} albedo"),
                    format!("each channel must be in [0, 1], got {albedo}"),
                ));
            }
            let phase_key =
                if file.medium.single { "[medium.phase]".to_string() } else { format!("{key} phase") };
            section.phase.validate().at(phase_key)?;
            // The frameworks' keys are not mixed (checked here too: `auto` media resolve below).
            section.optical_depth_family()?;
            let tracked = if section.plan().spec.kind == MajorantKind::Auto {
                let (field, frame) = section.placed_field(dir)?;
                // Any structure records the same rays' law; a 16³ grid of method B's direct
                // bound keeps the walk cheap in sparse and contrasted media alike.
                let plan = MediumPlan::new(MajorantSpec::new(MajorantKind::GridBDirect));
                section.resolve(field, frame, &plan, None, Pilots::Synthetic).at(key.clone())?
            } else {
                section.build(dir, pinhole)?
            };
            let emission = section.emission(dir)?;
            if holders.is_empty() {
                // Bounded by its own box: an index-matched boundary with vacuum outside.
                placed.push(box_shape(&tracked).at(key.clone())?);
                surfaces.push(Surface {
                    material: None,
                    interior: Some(i as u32),
                    exterior: None,
                    emitter: None,
                    pass_through: true,
                });
            }
            media.push(SceneMedium { name: name.clone(), tracked, albedo, phase: section.phase, emission });
            sections.push((section, key));
        }

        // Lights: at most one environment, any number of the others, and the emitters.
        let mut environment: Option<Light> = None;
        let mut lights = Vec::new();
        for (i, l) in file.light.list.iter().enumerate() {
            let key = if file.light.list.len() == 1 {
                "[light]".to_string()
            } else {
                format!("[[light]] {}", i + 1)
            };
            if let Some(env) = l.environment(dir, warnings)? {
                if environment.is_some() {
                    return Err(range(
                        key,
                        "a scene has at most one environment (envmap, constant or bundled)".into(),
                    ));
                }
                environment = Some(env);
                lights.push(SceneLight::Environment);
            } else if let Some(a) = l.analytic(key)? {
                lights.push(SceneLight::Analytic(a));
            }
        }
        lights.extend(area_lights);
        if lights.is_empty() {
            warnings.push("the scene has no light: the image will be black".into());
        }

        let camera_medium = match file.camera.medium() {
            None => None,
            Some(n) => Some(medium_of("[camera] medium", &Some(n.to_string()))?),
        };
        let scene = Scene::new(
            *camera,
            camera_medium,
            media,
            materials,
            Shapes::build(placed),
            surfaces,
            environment,
            lights,
        );
        scene.check_media().at("[[shape]] interior/exterior")?;

        // `auto`'s choices, priced on the rays a render of this world tracks through each medium.
        let wanted: Vec<bool> =
            sections.iter().map(|(s, _)| s.plan().spec.kind == MajorantKind::Auto).collect();
        if !wanted.contains(&true) {
            return Ok(scene);
        }
        let pilots = world_pilots(&scene, &settings.path, settings.integrator, &wanted);
        let mut scene = scene;
        for (i, (section, key)) in sections.iter().enumerate() {
            if !wanted[i] {
                continue;
            }
            let reference = &scene.media[i].tracked.flights;
            let (field, frame) = (reference.field().clone(), reference.frame());
            let plan = section.plan();
            let pilots = Pilots::World(&pilots[i]);
            let tracked = section.resolve(field, frame, &plan, pinhole, pilots).at(key.clone())?;
            scene = scene.with_tracked_medium(i, tracked);
        }
        Ok(scene)
    }
}

fn list_names<'a>(names: impl IntoIterator<Item = &'a String>) -> String {
    let v: Vec<String> = names.into_iter().map(|n| format!("'{n}'")).collect();
    if v.is_empty() { "none".into() } else { v.join(", ") }
}

/// `m` with its box: as given, or (omitted, for any density but `vdb`) the world box of the
/// shapes it fills.
fn with_box_from(m: &MediumSection, holders: &[&PlacedShape], name: &str) -> Result<MediumSection, KeyError> {
    let vdb = matches!(m.density, super::format::DensitySection::Vdb { .. });
    if vdb || (m.box_min.is_some() && m.box_max.is_some()) || holders.is_empty() {
        return Ok(m.clone());
    }
    if m.box_min.is_some() || m.box_max.is_some() {
        return Err(range(
            format!("[[medium]] '{name}' box_min/box_max"),
            "give both corners, or neither".into(),
        ));
    }
    let mut b: Option<Aabb> = None;
    for h in holders {
        let hb = placed_bounds(h);
        b = Some(match b {
            None => hb,
            Some(b) => Aabb::new(b.min.min(hb.min), b.max.max(hb.max)),
        });
    }
    let b = b.expect("at least one holder");
    Ok(MediumSection { box_min: Some(b.min.into()), box_max: Some(b.max.into()), ..m.clone() })
}

/// The placed shape of `[[shape]]` `s`.
fn place(
    s: &ShapeSection,
    dir: &Path,
    key: &str,
    meshes: &mut HashMap<std::path::PathBuf, (Arc<TriangleMesh>, MeshReport)>,
    warnings: &mut Vec<String>,
) -> Result<PlacedShape, KeyError> {
    let user = s.transform.as_ref().map(|t| affine(t, key)).transpose()?.unwrap_or(DAffine3::IDENTITY);
    let finite = |v: [f32; 3], what: &str| -> Result<DVec3, KeyError> {
        let v = Vec3::from(v);
        if v.is_finite() {
            Ok(v.as_dvec3())
        } else {
            Err(range(format!("{key} {what}"), format!("must be finite, got {v}")))
        }
    };
    let (shape, local) = match &s.geometry {
        GeometrySection::Sphere { center, radius } => {
            if !(radius.is_finite() && *radius > 0.0) {
                return Err(range(format!("{key} radius"), format!("must be finite and > 0, got {radius}")));
            }
            let c = finite(*center, "center")?;
            (Shape::Sphere { radius: *radius }, DAffine3::from_translation(c))
        }
        GeometrySection::Rectangle => (Shape::Rectangle, DAffine3::IDENTITY),
        GeometrySection::Disk => (Shape::Disk, DAffine3::IDENTITY),
        GeometrySection::Cuboid { min, max } => {
            let b = Aabb::new(Vec3::from(*min), Vec3::from(*max));
            b.validate().at(format!("{key} min/max"))?;
            let (lo, hi) = (b.min.as_dvec3(), b.max.as_dvec3());
            (
                Shape::Cuboid,
                DAffine3::from_scale_rotation_translation(0.5 * (hi - lo), DQuat::IDENTITY, 0.5 * (lo + hi)),
            )
        }
        GeometrySection::Mesh { path } => {
            let full = dir.join(path);
            let mesh = match meshes.get(&full) {
                Some((m, _)) => m.clone(),
                None => {
                    let (mesh, report) = read_mesh(&full).at(format!("{key} path"))?;
                    if report.degenerate_skipped > 0 {
                        warnings.push(format!(
                            "{}: {} degenerate triangles skipped",
                            full.display(),
                            report.degenerate_skipped
                        ));
                    }
                    let m = Arc::new(mesh);
                    meshes.insert(full, (m.clone(), report));
                    m
                }
            };
            (Shape::Mesh(mesh), DAffine3::IDENTITY)
        }
    };
    let to_world = Transform::from_affine(user * local).at(format!("{key} transform"))?;
    Ok(PlacedShape::new(shape, to_world))
}

/// A shape's `transform` as an affine map.
fn affine(t: &ShapeTransform, key: &str) -> Result<DAffine3, KeyError> {
    let key = format!("{key} transform");
    if let Some(m) = &t.matrix {
        if t.translate.is_some() || t.rotate.is_some() || t.scale.is_some() {
            return Err(range(key, "give either `matrix` or translate/rotate/scale, not both".into()));
        }
        let [r0, r1, r2, r3] = match m[..] {
            [a, b, c, d, e, f, g, h, i, j, k, l, m, n, o, p] => {
                [[a, b, c, d], [e, f, g, h], [i, j, k, l], [m, n, o, p]]
            }
            _ => {
                return Err(range(
                    key,
                    format!("`matrix` needs 16 numbers (row-major 4x4), got {}", m.len()),
                ));
            }
        };
        if r3 != [0.0, 0.0, 0.0, 1.0] {
            return Err(range(
                key,
                format!("the matrix's last row must be 0 0 0 1 (an affine map), got {r3:?}"),
            ));
        }
        let rows = [r0, r1, r2, r3].map(|r| r.map(f64::from));
        let mat = DMat4::from_cols_array_2d(&rows).transpose();
        return Ok(DAffine3::from_mat4(mat));
    }
    let translate = Vec3::from(t.translate.unwrap_or([0.0; 3]));
    if !translate.is_finite() {
        return Err(range(key, format!("translate must be finite, got {translate}")));
    }
    let scale = match t.scale {
        None => Vec3::ONE,
        Some(s) => s.rgb(),
    };
    if !(scale.is_finite() && scale.cmpne(Vec3::ZERO).all()) {
        return Err(range(key, format!("scale must be finite and non-zero on every axis, got {scale}")));
    }
    let rotations: Vec<_> = match &t.rotate {
        None => Vec::new(),
        Some(Rotations::One(r)) => vec![*r],
        Some(Rotations::Many(v)) => v.clone(),
    };
    let mut rotation = DQuat::IDENTITY;
    for r in rotations {
        let axis = Vec3::from(r.axis).as_dvec3();
        if !(axis.is_finite() && axis.length() > 0.0 && r.degrees.is_finite()) {
            return Err(range(
                key,
                format!(
                    "rotate needs a finite non-zero axis and finite degrees, got {axis} and {}",
                    r.degrees
                ),
            ));
        }
        rotation = DQuat::from_axis_angle(axis.normalize(), f64::from(r.degrees).to_radians()) * rotation;
    }
    Ok(DAffine3::from_scale_rotation_translation(scale.as_dvec3(), rotation, translate.as_dvec3()))
}
