//! Materials: how light scatters at a surface (BSDFs), in a local shading frame.
//!
//! **Frame and directions.** Everything here is in the surface's local frame
//! ([`crate::geometry::Frame::from_z`] of the geometric normal): z is the normal n, which
//! points to the shape's **exterior**. Both directions point *away* from the surface, as in
//! [`crate::phase`]: `wo` towards where the light goes (back along the camera path), `wi`
//! towards where it comes from. `wo.z > 0` means the path arrives from the exterior; a
//! reflection keeps the sign of z, a transmission flips it. Directions are unit vectors.
//!
//! **Indices of refraction.** `eta` = n_interior / n_exterior (Mitsuba 3's `int_ior/ext_ior`):
//! a glass sphere in air has η = 1.5, an air bubble in water η = 1/1.33.
//!
//! **Transport mode.** Values are for *radiance* carried along camera paths: a transmission
//! from the side of `wo` (index n_o) to the side of `wi` (index n_i) scales radiance by
//! (n_o/n_i)², i.e. by 1/η² for a camera path entering the interior (pbrt-v4's
//! `TransportMode::Radiance`, Mitsuba 3's `TransportMode::Radiance`). Reflections are
//! reciprocal, f(wo, wi) = f(wi, wo); transmissions obey f(wi, wo) = (n_i/n_o)² f(wo, wi).
//!
//! **What the functions return.** [`Material::eval`] is f(wo, wi)·|cos θᵢ| (so a path
//! multiplies by eval/pdf), [`Material::pdf`] the density of [`Material::sample`] per
//! steradian, and `sample` returns the weight f·|cos θᵢ|/pdf directly. Delta lobes (smooth
//! dielectric, interface) have `eval = pdf = 0`; their samples carry `delta = true`, the
//! weight, and as `pdf` the discrete probability of the chosen lobe.
//!
//! Scene files write (`[[material]]`, tagged by `type`, names as Mitsuba 3's plugins):
//!
//! ```toml
//! [[material]]
//! type = "diffuse"
//! reflectance = [0.8, 0.8, 0.8]
//! two_sided = true
//! ```
//!
//! | `type` | parameters | meaning |
//! |--------|------------|---------|
//! | `diffuse` | `reflectance` RGB in [0, 1] | Lambertian, f = R/π, exterior side only unless `two_sided` |
//! | `dielectric` | `eta` > 0 | smooth boundary: delta reflection + refraction, Fresnel-weighted |
//! | `roughdielectric` | `eta` > 0, ≠ 1; `alpha` ≥ 10⁻⁴ | GGX rough boundary (Walter et al. 2007), visible normals sampled |
//! | `roughconductor` | `alpha` ≥ 10⁻⁴; `eta` RGB ≥ 0 (default 0), `k` RGB ≥ 0 (default 1) | GGX metal with complex Fresnel; the default η = 0, k = 1 reflects everything (Mitsuba's `none`) |
//! | `interface` | — | index-matched boundary between media: wi = −wo, weight 1 |
//!
//! `alpha` is Mitsuba 3's GGX roughness α (not squared here: α = 0.05 is nearly a mirror, α = 1
//! very rough); both rough BSDFs use the separable Smith term G1(wo)·G1(wi) as Mitsuba 3 does.
//! A conductor's `eta` and `k` are relative to the exterior medium, per RGB channel (e.g. gold
//! ≈ η (0.143, 0.374, 1.442), k (3.983, 2.385, 1.603), a commonly quoted RGB fit; for a
//! per-pixel comparison give Mitsuba the same RGB `eta` and `k` rather than a named preset). A rough BSDF loses the energy of
//! light that would scatter between facets more than once (single scattering only, like
//! Mitsuba's): a white rough conductor reflects ≈ 0.99 at α = 0.05 and normal incidence.
//!
//! `two_sided` (default `false`) makes a reflective BSDF seen from the interior side act as
//! seen from the exterior (Mitsuba 3's `twosided`); a one-sided reflector is black from
//! behind. It is an error on BSDFs that transmit, which are two-sided by nature.

pub mod dielectric;
pub mod diffuse;
pub mod fresnel;
pub mod microfacet;
pub mod rough_conductor;
pub mod rough_dielectric;

use crate::color::Rgb;
use glam::Vec3;

/// One sampled incident direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    /// Unit direction towards where the light comes from (local frame).
    pub wi: Vec3,
    /// f(wo, wi)·|cos θᵢ| / pdf: what the path throughput is multiplied by.
    pub weight: Rgb,
    /// For a non-delta sample the density per steradian, equal to [`Material::pdf`]; for a
    /// delta sample the discrete probability of the lobe chosen (reflection or refraction).
    pub pdf: f32,
    /// Whether `wi` came from a delta lobe (no light sampling, no MIS at the next hit).
    pub delta: bool,
    /// Whether `wi` is on the other side of the surface from `wo` (the path changes medium).
    pub transmitted: bool,
}

/// A material is invalid; each message names the parameter.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MaterialError {
    /// Diffuse reflectance NaN or outside [0, 1].
    #[error("diffuse reflectance must be finite with every channel in [0, 1], got {0}")]
    Reflectance(Rgb),
    /// A dielectric's index ratio is not a positive finite number.
    #[error("{bsdf} eta (interior IOR / exterior IOR) must be finite and positive, got {eta}")]
    Eta {
        /// The `type` of the BSDF.
        bsdf: &'static str,
        /// The rejected value.
        eta: f32,
    },
    /// An index ratio of exactly 1 on a rough dielectric, whose refraction is then a delta.
    #[error(
        "roughdielectric eta must differ from 1: an index-matched rough boundary refracts \
         nothing (use type = \"interface\" or \"dielectric\")"
    )]
    IndexMatchedRough,
    /// Roughness NaN, infinite or too small.
    #[error(
        "{bsdf} roughness alpha must be finite and at least {MIN_ALPHA:e} (use \"dielectric\" \
         for a perfectly smooth boundary), got {alpha}"
    )]
    Alpha {
        /// The `type` of the BSDF.
        bsdf: &'static str,
        /// The rejected value.
        alpha: f32,
    },
    /// A conductor's complex index η + ik has a negative, NaN or infinite part, or is 0.
    #[error(
        "roughconductor eta and k must be finite and non-negative per channel, and not both \
         0 in any channel, got eta = {eta}, k = {k}"
    )]
    ConductorIor {
        /// Real part per channel.
        eta: Rgb,
        /// Imaginary part (extinction) per channel.
        k: Rgb,
    },
    /// `two_sided` on a BSDF that transmits.
    #[error(
        "two_sided applies only to reflective BSDFs (diffuse, roughconductor); {bsdf} \
         transmits light and is two-sided by nature"
    )]
    TwoSided {
        /// The `type` of the BSDF.
        bsdf: &'static str,
    },
}

/// The closed set of BSDFs, as scene files write them (`type = "diffuse"`, …).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum Bsdf {
    /// Lambertian reflection, f = R/π on the exterior side.
    Diffuse {
        /// Albedo R per channel, in [0, 1].
        reflectance: Rgb,
    },
    /// A smooth boundary between two dielectrics: delta reflection and refraction chosen by
    /// their Fresnel probabilities.
    Dielectric {
        /// n_interior / n_exterior, > 0.
        eta: f32,
    },
    /// A rough dielectric boundary: GGX microfacets, each a smooth dielectric.
    RoughDielectric {
        /// n_interior / n_exterior, > 0 and ≠ 1.
        eta: f32,
        /// GGX roughness α (Mitsuba's `alpha`).
        alpha: f32,
    },
    /// A rough metal: GGX microfacets with the conductor Fresnel term.
    RoughConductor {
        /// Real part of the complex IOR relative to the exterior, per channel.
        #[serde(default)]
        eta: Rgb,
        /// Extinction coefficient k (imaginary part), per channel.
        #[serde(default = "one")]
        k: Rgb,
        /// GGX roughness α (Mitsuba's `alpha`).
        alpha: f32,
    },
    /// An index-matched boundary between two media: light passes straight through
    /// (wi = −wo, weight 1, a delta). It only marks where the medium changes.
    Interface,
}

impl Bsdf {
    /// The scene-file `type` of the BSDF.
    pub fn name(&self) -> &'static str {
        match self {
            Bsdf::Diffuse { .. } => "diffuse",
            Bsdf::Dielectric { .. } => "dielectric",
            Bsdf::RoughDielectric { .. } => "roughdielectric",
            Bsdf::RoughConductor { .. } => "roughconductor",
            Bsdf::Interface => "interface",
        }
    }

    /// Whether light can pass to the other side (so the BSDF cannot be `two_sided`).
    pub fn transmits(&self) -> bool {
        match self {
            Bsdf::Diffuse { .. } | Bsdf::RoughConductor { .. } => false,
            Bsdf::Dielectric { .. } | Bsdf::RoughDielectric { .. } | Bsdf::Interface => true,
        }
    }

    /// f·|cos θᵢ| of the BSDF as defined on the exterior side (see [`Material::eval`]).
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        match *self {
            Bsdf::Diffuse { reflectance } => diffuse::eval(reflectance, wo, wi),
            Bsdf::RoughDielectric { eta, alpha } => rough_dielectric::eval(eta, alpha, wo, wi),
            Bsdf::RoughConductor { eta, k, alpha } => rough_conductor::eval(eta, k, alpha, wo, wi),
            Bsdf::Dielectric { .. } | Bsdf::Interface => Rgb::ZERO,
        }
    }

    /// The density of [`sample`](Self::sample) per steradian (0 for delta lobes).
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        match *self {
            Bsdf::Diffuse { .. } => diffuse::pdf(wo, wi),
            Bsdf::RoughDielectric { eta, alpha } => rough_dielectric::pdf(eta, alpha, wo, wi),
            Bsdf::RoughConductor { alpha, .. } => rough_conductor::pdf(alpha, wo, wi),
            Bsdf::Dielectric { .. } | Bsdf::Interface => 0.0,
        }
    }

    /// Samples `wi` given `wo` (see [`Material::sample`]).
    #[inline]
    pub fn sample(&self, wo: Vec3, u_lobe: f32, u: [f32; 2]) -> Option<BsdfSample> {
        match *self {
            Bsdf::Diffuse { reflectance } => diffuse::sample(reflectance, wo, u),
            Bsdf::Dielectric { eta } => dielectric::sample(eta, wo, u_lobe),
            Bsdf::RoughDielectric { eta, alpha } => rough_dielectric::sample(eta, alpha, wo, u_lobe, u),
            Bsdf::RoughConductor { eta, k, alpha } => rough_conductor::sample(eta, k, alpha, wo, u),
            Bsdf::Interface => {
                Some(BsdfSample { wi: -wo, weight: Rgb::ONE, pdf: 1.0, delta: true, transmitted: true })
            }
        }
    }

    /// Whether some lobe is not a delta, so that light sampling can contribute.
    pub fn has_non_delta(&self) -> bool {
        match self {
            Bsdf::Diffuse { .. } | Bsdf::RoughDielectric { .. } | Bsdf::RoughConductor { .. } => true,
            Bsdf::Dielectric { .. } | Bsdf::Interface => false,
        }
    }
}

/// A BSDF as placed on a shape, with its sidedness.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Material {
    /// The scattering function; its `type` and parameters sit at the top level of the table.
    #[serde(flatten)]
    pub bsdf: Bsdf,
    /// A reflective BSDF seen from the interior side acts as seen from the exterior
    /// (Mitsuba 3's `twosided`); only for BSDFs that do not transmit.
    #[serde(default)]
    pub two_sided: bool,
}

impl Material {
    /// A one-sided material.
    pub fn new(bsdf: Bsdf) -> Self {
        Self { bsdf, two_sided: false }
    }

    /// Checks the parameters (finite, in range) and that `two_sided` is only set on
    /// reflective BSDFs.
    pub fn validate(&self) -> Result<(), MaterialError> {
        match self.bsdf {
            Bsdf::Diffuse { reflectance } => {
                if !(reflectance.is_finite()
                    && reflectance.cmpge(Rgb::ZERO).all()
                    && reflectance.cmple(Rgb::ONE).all())
                {
                    return Err(MaterialError::Reflectance(reflectance));
                }
            }
            Bsdf::Dielectric { eta } => check_eta("dielectric", eta)?,
            Bsdf::RoughDielectric { eta, alpha } => {
                check_eta("roughdielectric", eta)?;
                if eta == 1.0 {
                    return Err(MaterialError::IndexMatchedRough);
                }
                check_alpha("roughdielectric", alpha)?;
            }
            Bsdf::RoughConductor { eta, k, alpha } => {
                let non_negative = |c: Rgb| c.is_finite() && c.cmpge(Rgb::ZERO).all();
                if !(non_negative(eta) && non_negative(k) && (eta + k).cmpgt(Rgb::ZERO).all()) {
                    return Err(MaterialError::ConductorIor { eta, k });
                }
                check_alpha("roughconductor", alpha)?;
            }
            Bsdf::Interface => {}
        }
        if self.two_sided && self.bsdf.transmits() {
            return Err(MaterialError::TwoSided { bsdf: self.bsdf.name() });
        }
        Ok(())
    }

    /// The local directions the BSDF sees: mirrored to the exterior side when a two-sided
    /// material is met from the interior (Mitsuba's `twosided` flips both z components).
    #[inline]
    fn oriented(&self, wo: Vec3, wi: Vec3) -> (Vec3, Vec3) {
        if self.two_sided && wo.z < 0.0 { (flip_z(wo), flip_z(wi)) } else { (wo, wi) }
    }

    /// f(wo, wi)·|cos θᵢ|; 0 for delta lobes and for directions a lobe cannot connect.
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        let (wo, wi) = self.oriented(wo, wi);
        self.bsdf.eval(wo, wi)
    }

    /// The density per steradian with which [`sample`](Self::sample) returns `wi`; 0 for
    /// delta lobes.
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let (wo, wi) = self.oriented(wo, wi);
        self.bsdf.pdf(wo, wi)
    }

    /// Samples `wi` from uniforms: `u_lobe` chooses a lobe (reflection or refraction) where
    /// there are two, `u` the direction within it. `None` when nothing can scatter (a
    /// one-sided reflector seen from behind, a grazing `wo`, or a sampled direction on the
    /// wrong side of the surface); the failure probability is the mass `pdf` lacks.
    #[inline]
    pub fn sample(&self, wo: Vec3, u_lobe: f32, u: [f32; 2]) -> Option<BsdfSample> {
        if self.two_sided && wo.z < 0.0 {
            let s = self.bsdf.sample(flip_z(wo), u_lobe, u)?;
            return Some(BsdfSample { wi: flip_z(s.wi), ..s });
        }
        self.bsdf.sample(wo, u_lobe, u)
    }

    /// Whether light sampling (next-event estimation) can contribute: some lobe is not a delta.
    #[inline]
    pub fn has_non_delta(&self) -> bool {
        self.bsdf.has_non_delta()
    }

    /// Whether this is an index-matched [`Bsdf::Interface`] (a boundary between media only).
    #[inline]
    pub fn is_interface(&self) -> bool {
        matches!(self.bsdf, Bsdf::Interface)
    }
}

/// The mirror image in the tangent plane.
#[inline]
fn flip_z(v: Vec3) -> Vec3 {
    Vec3::new(v.x, v.y, -v.z)
}

/// The smallest roughness accepted: below it the lobe is narrower than f32 resolves in the
/// half-vector (≈ 10⁻⁷ rad) by less than three orders of magnitude.
pub const MIN_ALPHA: f32 = 1e-4;

/// α must be finite and at least [`MIN_ALPHA`].
fn check_alpha(bsdf: &'static str, alpha: f32) -> Result<(), MaterialError> {
    if alpha.is_finite() && alpha >= MIN_ALPHA { Ok(()) } else { Err(MaterialError::Alpha { bsdf, alpha }) }
}

/// serde default of a conductor's k: 1 (with η = 0, Mitsuba's perfectly reflecting `none`).
fn one() -> Rgb {
    Rgb::ONE
}

/// η must be a positive finite number.
fn check_eta(bsdf: &'static str, eta: f32) -> Result<(), MaterialError> {
    if eta.is_finite() && eta > 0.0 { Ok(()) } else { Err(MaterialError::Eta { bsdf, eta }) }
}

#[cfg(test)]
mod tests;
