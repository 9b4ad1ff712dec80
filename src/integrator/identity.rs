//! What a render's image depends on, written into its checkpoint and partial files so that a
//! resume or a merge can refuse films of another scene or other settings, and say which.
//!
//! The entries describe the *resolved* scene — what the renderer reads after the scene file
//! was parsed, flags applied, the density built, `auto` decided and the light loaded — not
//! the file's bytes: two spellings of one scene agree, and one spelling that builds a
//! different grid on another machine (another libm) does not. Small parts are their `Debug`
//! text (every field; f32s exactly, shortest round trip); bulk data — voxels, environment-map
//! texels — is a SHA-256 of its f32 bits (formatting millions of floats as text would take
//! seconds), and the majorant structure, derived from the rest, a SHA-256 of its `Debug` text.
//! [`identity`] destructures the scene exhaustively, so a field added to [`Scene`] fails to
//! compile until it is described here. Settings that do not change the image (threads,
//! output paths, exposure, the number of passes, which a film file records as its range)
//! are left out.

use std::fmt::{Debug, Write as _};

use sha2::{Digest, Sha256};

use crate::density::{DensityField, field::DensitySource};
use crate::film::file::Identity;
use crate::light::Light;
use crate::scene::{Scene, SceneMedium};
use crate::shape::{PlacedShape, Shape};
use crate::tracking::TrackedMedium;

use super::RenderSettings;

/// Texts longer than this are stored as a digest.
const INLINE_CHARS: usize = 160;

/// The provenance a film file of this render carries: this Kiri's version, the render's
/// identity, and the PNG exposure to use when the file is merged.
pub fn provenance(scene: &Scene, settings: &RenderSettings, exposure: f32) -> crate::film::file::Provenance {
    crate::film::file::Provenance {
        kiri_version: env!("CARGO_PKG_VERSION").into(),
        identity: identity(scene, settings),
        exposure,
    }
}

/// The identity of rendering `scene` with `settings`.
pub fn identity(scene: &Scene, settings: &RenderSettings) -> Identity {
    // `alone_in_box` and `sole_box_medium` are derived from the rest (shortcuts, not parts of
    // the world).
    let Scene {
        camera,
        camera_medium,
        media,
        materials,
        shapes,
        surfaces,
        environment,
        lights,
        alone_in_box: _,
        sole_box_medium: _,
    } = scene;
    let mut id = Identity::new();
    id.push("image size", format!("{}x{}", camera.width, camera.height));
    id.push("camera", describe(camera));
    for (i, m) in media.iter().enumerate() {
        let SceneMedium { name, tracked, albedo, phase, emission } = m;
        // The shadow rays' structure is derived from the flights'.
        let TrackedMedium { flights: medium, shadow: _ } = tracked;
        // The first medium's entries keep their names, so one-medium films stay comparable.
        let key = |what: &str| if i == 0 { what.to_string() } else { format!("medium {i} {what}") };
        if i > 0 {
            id.push(key("name"), name.clone());
        }
        id.push(key("density field"), describe_field(medium.field()));
        id.push(key("free-path model"), describe(&medium.model()));
        id.push(key("first flight"), medium.first_flight().to_string());
        id.push(key("majorant"), format!("{}: {}", medium.majorant().kind(), describe(medium.majorant())));
        id.push(key("auto choice"), describe(&medium.auto_choice()));
        id.push(key("camera majorant"), describe(&medium.camera_majorant().map(|c| c.summary())));
        id.push(key("tracking"), describe(&medium.tracking()));
        id.push(key("albedo"), describe(albedo));
        id.push(key("phase function"), describe(phase));
        // Only chromatic media name their channels, and only emissive ones their emission, so the films of all others stay comparable.
        if let Some(r) = medium.channels() {
            id.push(key("chromatic channels"), describe(&r));
        }
        if let Some(e) = emission {
            id.push(key("emission"), e.summary());
        }
    }
    match environment {
        Some(env) => id.push("light", describe_light(env)),
        None => id.push("light", "none"),
    }
    id.push("camera medium", describe(camera_medium));
    id.push("materials", describe(materials));
    for (i, (shape, surface)) in shapes.iter().zip(surfaces).enumerate() {
        id.push(format!("shape {i}"), format!("{} {}", describe_shape(shape), describe(surface)));
    }
    id.push("lights", describe(&lights.list()));
    id.push("seed", settings.seed.to_string());
    id.push("integrator", settings.integrator.to_string());
    id.push("max depth", settings.path.max_depth.to_string());
    id.push("russian roulette", settings.path.russian_roulette.to_string());
    id
}

/// Hex SHA-256 of f32 values' bits (little-endian).
fn digest_f32s(values: impl IntoIterator<Item = f32>) -> String {
    let mut hasher = Sha256::new();
    let mut buf = Vec::with_capacity(1 << 14);
    for v in values {
        buf.extend_from_slice(&v.to_bits().to_le_bytes());
        if buf.len() >= 1 << 14 {
            hasher.update(&buf);
            buf.clear();
        }
    }
    hasher.update(&buf);
    hex(&hasher.finalize())
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Box, scale and source; a grid's voxels by digest.
fn describe_field(field: &DensityField) -> String {
    let source = match field.source() {
        DensitySource::Constant(v) => format!("constant {v:?}"),
        DensitySource::Grid { grid, lookup } => format!(
            "grid {:?} {lookup:?}, voxels sha256 {}",
            grid.res(),
            digest_f32s(grid.data().iter().copied())
        ),
        DensitySource::Sparse { grid, lookup } => {
            let [nx, ny, nz] = grid.res().map(|n| n as i32);
            let lo = grid.active_lo();
            let voxels = (0..nz).flat_map(move |z| {
                (0..ny).flat_map(move |y| (0..nx).map(move |x| glam::IVec3::new(x, y, z)))
            });
            format!(
                "sparse {:?} from {lo:?} {lookup:?}, background {:?}, index-to-world {:?}, voxels sha256 {}",
                grid.res(),
                grid.background(),
                grid.index_to_world(),
                digest_f32s(voxels.map(|n| grid.at(n)))
            )
        }
    };
    format!("{:?} scale {:?} {source}", field.bounds(), field.scale())
}

/// A shape's kind and placement; a mesh's vertices and triangles by digest.
fn describe_shape(shape: &PlacedShape) -> String {
    let kind = match &shape.shape {
        Shape::Mesh(m) => format!(
            "mesh of {} triangles, positions sha256 {}, triangles sha256 {}, normals {}",
            m.triangles.len(),
            digest_f32s(m.positions.iter().flat_map(|p| p.to_array())),
            digest_f32s(m.triangles.iter().flat_map(|t| t.map(f32::from_bits))),
            m.normals.as_ref().map_or("none".into(), |n| digest_f32s(n.iter().flat_map(|v| v.to_array()))),
        ),
        other => describe(other),
    };
    format!("{kind} placed {}", describe(&shape.to_world.to_world()))
}

/// A constant's radiance, or an environment map's parameters and texels by digest.
fn describe_light(light: &Light) -> String {
    match light {
        Light::Constant(c) => format!("constant {c:?}"),
        Light::Envmap(map) => {
            let [w, h] = map.size();
            let texels = (0..h).flat_map(|y| (0..w).flat_map(move |x| map.texel(x, y).to_array()));
            format!(
                "envmap {w}x{h} {:?} scale {:?} rotation {:?}, texels sha256 {}",
                map.mapping(),
                map.scale(),
                map.rotation_deg(),
                digest_f32s(texels)
            )
        }
    }
}

/// `value`'s `Debug` text, or its SHA-256 when longer than [`INLINE_CHARS`]; streamed, so a
/// large structure is never held as text.
fn describe(value: &impl Debug) -> String {
    struct Sink {
        head: String,
        chars: usize,
        buf: Vec<u8>,
        hasher: Sha256,
    }
    impl std::fmt::Write for Sink {
        fn write_str(&mut self, s: &str) -> std::fmt::Result {
            if self.head.len() <= INLINE_CHARS {
                self.head.push_str(s);
            }
            self.chars += s.chars().count();
            self.buf.extend_from_slice(s.as_bytes());
            if self.buf.len() >= 1 << 14 {
                self.hasher.update(&self.buf);
                self.buf.clear();
            }
            Ok(())
        }
    }
    let mut sink =
        Sink { head: String::new(), chars: 0, buf: Vec::with_capacity(1 << 15), hasher: Sha256::new() };
    write!(sink, "{value:?}").expect("writing to memory cannot fail");
    if sink.chars <= INLINE_CHARS {
        return sink.head;
    }
    sink.hasher.update(&sink.buf);
    format!("sha256 {} of {} characters of Debug text", hex(&sink.hasher.finalize()), sink.chars)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrator::StopCondition;
    use crate::integrator::test_scene::tiny_scene;

    #[test]
    fn equal_for_equal_scenes_and_names_what_differs() {
        let settings = RenderSettings::default();
        let id = identity(&tiny_scene(4.0, 8, 6), &settings);
        assert_eq!(id, identity(&tiny_scene(4.0, 8, 6), &settings), "rebuilding a scene gives its identity");
        let other_run = RenderSettings { threads: 3, stop: StopCondition::Spp(1000), ..settings };
        assert_eq!(
            identity(&tiny_scene(4.0, 8, 6), &other_run),
            id,
            "threads and spp do not change the image"
        );

        let seed = RenderSettings { seed: 99, ..settings };
        assert_eq!(
            id.differences(&identity(&tiny_scene(4.0, 8, 6), &seed), "a", "b"),
            ["seed: 1 in a, 99 in b"]
        );
        let diff = id.differences(&identity(&tiny_scene(4.0 * (1.0 + 1e-6), 8, 6), &settings), "a", "b");
        assert!(
            diff.iter().any(|d| d.starts_with("density field: ") && d.contains("voxels sha256")),
            "{diff:?}"
        );
        assert!(diff.iter().all(|d| !d.starts_with("camera") && !d.starts_with("seed")), "{diff:?}");
        let diff = id.differences(&identity(&tiny_scene(4.0, 9, 6), &settings), "a", "b");
        assert!(diff[0].starts_with("image size: 8x6 in a, 9x6 in b"), "{diff:?}");
    }

    #[test]
    fn short_texts_inline_long_ones_digested() {
        assert_eq!(describe(&[1.5f32, 0.1]), "[1.5, 0.1]");
        let long = describe(&vec![0.25f32; 1000]);
        assert!(long.starts_with("sha256 ") && long.ends_with(" of 6000 characters of Debug text"), "{long}");
        assert_ne!(long, describe(&vec![0.25f32; 1001]));
    }
}
