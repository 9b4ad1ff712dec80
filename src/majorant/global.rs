//! `global`: one majorant for the whole medium — plain delta tracking, the baseline.

use crate::density::DensityField;
use crate::free_path::ExtinctionLaw;
use crate::free_path::law::ROUNDING_GUARD;
use crate::geometry::Ray;

use super::{MajorantSegment, MajorantStructure};

/// The maximum of τ over the medium; the bound is sup_s σ(τ_max, s) (= τ_max for `gamma2`).
#[derive(Clone, Copy, Debug)]
pub struct GlobalMajorant {
    tau_max: f32,
}

impl GlobalMajorant {
    /// The bound of `field`.
    pub fn new(field: &DensityField) -> Self {
        Self { tau_max: field.tau_max() }
    }

    /// The largest τ of the medium.
    pub fn tau_max(&self) -> f32 {
        self.tau_max
    }
}

impl MajorantStructure for GlobalMajorant {
    type Segments<'a, L: ExtinctionLaw + 'a> = std::option::IntoIter<MajorantSegment>;

    fn segments<'a, L: ExtinctionLaw + 'a>(
        &'a self,
        _ray: &Ray,
        t_min: f32,
        t_max: f32,
        law: L,
        _s_offset: f32,
    ) -> Self::Segments<'a, L> {
        let sigma_maj = law.sigma_sup(self.tau_max) * ROUNDING_GUARD;
        (t_min < t_max)
            .then_some(MajorantSegment { t_min, t_max, sigma_maj, tau_max: self.tau_max })
            .into_iter()
    }

    fn bytes(&self) -> usize {
        std::mem::size_of::<Self>()
    }
}
