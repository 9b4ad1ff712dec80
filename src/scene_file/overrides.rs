//! Settings given beside a scene file that take precedence over its own: the command line's
//! flags and the Python package's keyword arguments are both an [`Overrides`], applied to the
//! parsed file before it is validated, so the two can never apply them differently.

use std::ops::Range;
use std::path::PathBuf;

use crate::integrator::IntegratorKind;
use crate::majorant::MajorantKind;

use super::format::{Resolution, SceneFile};

/// What to override; `None` (or `false`) keeps the file's value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// `[render] spp`; with `time_limit`, the cap.
    pub spp: Option<u32>,
    /// `[render] time_limit`, seconds.
    pub time_limit: Option<f64>,
    /// Render only passes `[A, B)`: sets `spp = B` and drops any time limit.
    pub passes: Option<Range<u32>>,
    /// Every medium's `[medium.majorant] structure`.
    pub majorant: Option<MajorantKind>,
    /// Every medium's `[medium.majorant] res`.
    pub majorant_res: Option<[usize; 3]>,
    /// Every medium's `[medium.tracking] two_stage`.
    pub two_stage: Option<bool>,
    /// Every medium's `[medium.tracking] residual`.
    pub residual: Option<bool>,
    /// The camera's `width` and `height`.
    pub res: Option<(u32, u32)>,
    /// `[render] seed`.
    pub seed: Option<u64>,
    /// `[render] threads`.
    pub threads: Option<usize>,
    /// `[render] integrator`.
    pub integrator: Option<IntegratorKind>,
    /// `[render] output`.
    pub output: Option<PathBuf>,
    /// Turns `[render] variance` on (never off).
    pub variance: bool,
}

impl Overrides {
    /// Writes the overrides into `file` (the medium settings into every medium).
    pub fn apply(&self, file: &mut SceneFile) {
        for medium in file.medium.iter_mut() {
            if let Some(kind) = self.majorant {
                medium.majorant.structure = kind;
            }
            if let Some(two_stage) = self.two_stage {
                medium.tracking.two_stage = Some(two_stage);
            }
            if let Some(residual) = self.residual {
                medium.tracking.residual = Some(residual);
            }
            if let Some(res) = self.majorant_res {
                medium.majorant.res = Resolution::Axes(res);
            }
        }
        if let Some((w, h)) = self.res {
            let (width, height) = file.camera.size_mut();
            (*width, *height) = (w, h);
        }
        if self.spp.is_some() || self.time_limit.is_some() {
            file.render.spp = self.spp;
            file.render.time_limit = self.time_limit;
        }
        if let Some(passes) = &self.passes {
            file.render.spp = Some(passes.end);
            file.render.time_limit = None;
        }
        if let Some(seed) = self.seed {
            file.render.seed = seed;
        }
        if let Some(t) = self.threads {
            file.render.threads = t;
        }
        if let Some(i) = self.integrator {
            file.render.integrator = i;
        }
        if let Some(o) = &self.output {
            file.render.output = o.clone();
        }
        file.render.variance |= self.variance;
    }
}
