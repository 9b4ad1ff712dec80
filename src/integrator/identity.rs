//! What a render's image depends on, written into its checkpoint and partial files so that a
//! resume or a merge can refuse films of another scene or other settings, and say which.
//!
//! The entries describe the *resolved* scene — what the renderer actually reads, after the
//! scene file was parsed, flags applied, the density built, `auto` decided and the light
//! loaded — not the file's bytes: two spellings of one scene agree, and one spelling read on
//! machines whose libm builds a different noise grid does not. Each value is the part's
//! `Debug` text, which prints every field (f32s exactly, shortest round trip), so a field
//! added to the scene later is covered without touching this module. Long texts (voxel
//! grids, environment maps, majorant structures) are replaced by their SHA-256. Settings that
//! do not change the image (threads, output paths, exposure, the number of passes, which the
//! film file records as its range) are left out.

use std::fmt::{Debug, Write as _};

use sha2::{Digest, Sha256};

use crate::film::file::Identity;
use crate::scene::Scene;

use super::RenderSettings;

/// Texts longer than this are stored as a digest.
const INLINE_CHARS: usize = 160;

/// The identity of rendering `scene` with `settings`.
pub fn identity(scene: &Scene, settings: &RenderSettings) -> Identity {
    let mut id = Identity::new();
    let medium = &scene.medium;
    id.push("image size", format!("{}x{}", scene.camera.width, scene.camera.height));
    id.push("camera", describe(&scene.camera));
    id.push("density field", describe(medium.field()));
    id.push("free-path model", describe(&medium.model()));
    id.push("first flight", medium.first_flight().to_string());
    id.push("majorant", format!("{}: {}", medium.majorant().kind(), describe(medium.majorant())));
    id.push("tracking", describe(&medium.tracking()));
    id.push("albedo", describe(&scene.albedo));
    id.push("phase function", describe(&scene.phase));
    id.push("light", describe(&scene.light));
    // Everything above and whatever else the scene holds, in one digest.
    id.push("whole scene", describe(scene));
    id.push("seed", settings.seed.to_string());
    id.push("integrator", settings.integrator.to_string());
    id.push("max depth", settings.path.max_depth.to_string());
    id.push("russian roulette", settings.path.russian_roulette.to_string());
    id
}

/// `value`'s `Debug` text, or its SHA-256 when longer than [`INLINE_CHARS`]; streamed, so a
/// large grid is never held as text.
fn describe(value: &impl Debug) -> String {
    struct Sink {
        head: String,
        chars: usize,
        hasher: Sha256,
    }
    impl std::fmt::Write for Sink {
        fn write_str(&mut self, s: &str) -> std::fmt::Result {
            self.hasher.update(s.as_bytes());
            if self.head.len() <= INLINE_CHARS {
                self.head.push_str(s);
            }
            self.chars += s.chars().count();
            Ok(())
        }
    }
    let mut sink = Sink { head: String::new(), chars: 0, hasher: Sha256::new() };
    write!(sink, "{value:?}").expect("writing to memory cannot fail");
    if sink.chars <= INLINE_CHARS {
        return sink.head;
    }
    let digest: String = sink.hasher.finalize().iter().map(|b| format!("{b:02x}")).collect();
    format!("sha256 {digest} of {} characters of Debug text", sink.chars)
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
        let other_run = RenderSettings { threads: 3, stop: StopCondition::Spp(1000), progress: true, ..settings };
        assert_eq!(identity(&tiny_scene(4.0, 8, 6), &other_run), id, "threads and spp do not change the image");

        let seed = RenderSettings { seed: 99, ..settings };
        assert_eq!(id.differences(&identity(&tiny_scene(4.0, 8, 6), &seed), "a", "b"), ["seed: 1 in a, 99 in b"]);
        let diff = id.differences(&identity(&tiny_scene(4.0 * (1.0 + 1e-6), 8, 6), &settings), "a", "b");
        assert!(diff.iter().any(|d| d.starts_with("density field: sha256 ")), "{diff:?}");
        assert!(diff.iter().any(|d| d.starts_with("whole scene: sha256 ")), "{diff:?}");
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
