//! `global`: one majorant for the whole medium — plain delta tracking, the baseline — and
//! `global-age`, its age-exact variant.

use crate::density::DensityField;
use crate::density::field::DensitySource;
use crate::free_path::ExtinctionLaw;
use crate::free_path::law::ROUNDING_GUARD;
use crate::geometry::Ray;

use super::{MajorantSegment, MajorantStructure, SegmentBound};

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
            .then_some(MajorantSegment {
                t_min,
                t_max,
                sigma_maj,
                tau_max: self.tau_max,
                bound: SegmentBound::Constant,
                tau_min: 0.0,
            })
            .into_iter()
    }

    fn bytes(&self) -> usize {
        std::mem::size_of::<Self>()
    }
}

/// `global-age`: one τ_max for the medium, and the bound σ̄(s) = σ(τ_max, s) · guard at every
/// age s ([`SegmentBound::AgeLaw`]) instead of its sup over ages: under `gamma2` it starts at 0
/// after a scattering, where σ does, rather than at τ_max. Over a constant density the bound is
/// the hazard itself ([`SegmentBound::AgeLawExact`]) and no tentative collision is null.
#[derive(Clone, Copy, Debug)]
pub struct GlobalAgeMajorant {
    tau_max: f32,
    uniform: bool,
}

impl GlobalAgeMajorant {
    /// The bound of `field`.
    pub fn new(field: &DensityField) -> Self {
        Self { tau_max: field.tau_max(), uniform: matches!(field.source(), DensitySource::Constant(_)) }
    }

    /// The largest τ of the medium.
    pub fn tau_max(&self) -> f32 {
        self.tau_max
    }
}

impl MajorantStructure for GlobalAgeMajorant {
    const AGE_EXACT: bool = true;
    type Segments<'a, L: ExtinctionLaw + 'a> = std::option::IntoIter<MajorantSegment>;

    fn segments<'a, L: ExtinctionLaw + 'a>(
        &'a self,
        _ray: &Ray,
        t_min: f32,
        t_max: f32,
        law: L,
        s_offset: f32,
    ) -> Self::Segments<'a, L> {
        let sigma_maj = law.bound(self.tau_max, s_offset + t_min, s_offset + t_max);
        let bound = if self.uniform { SegmentBound::AgeLawExact } else { SegmentBound::AgeLaw };
        (t_min < t_max)
            .then_some(MajorantSegment {
                t_min,
                t_max,
                sigma_maj,
                tau_max: self.tau_max,
                bound,
                tau_min: 0.0,
            })
            .into_iter()
    }

    fn bytes(&self) -> usize {
        std::mem::size_of::<Self>()
    }
}
