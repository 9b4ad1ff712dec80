//! Bitterli et al. 2018's framework: a transmittance family applied to optical depth.
//!
//! The seed paper puts heterogeneity inside the law, σ(τ(x), s). Bitterli, Ravichandran,
//! Müller, Wrenninge, Novák, Marschner and Jarosz ("A radiative transfer framework for
//! non-exponential media", SIGGRAPH Asia 2018) put it outside: a medium has an ordinary
//! extinction field σ_t(x) (1/length), a path's optical depth d = ∫ σ_t dt since the flight's
//! start, and a *family* says how likely a flight is to survive optical depth d. Two survivals
//! and two densities, by whether each end of the flight is correlated with the particles
//! ("medium", m: a real scattering event) or not ("surface", s: a surface, the camera, a
//! light), as functions of d (the paper's §4, Eqs. (9)–(12)):
//!
//! | symbol | meaning | Kiri method |
//! |---|---|---|
//! | T_ms(d) | survival of a flight from a scattering event (the medium transmittance T) | [`Family::t_ms`] |
//! | T_mm(d) = −T_ms′(d) | density of its free optical depth | [`Family::t_mm`] |
//! | T_ss(d) = σ̄ ∫_d^∞ T_ms | survival of a flight from a surface (uncorrelated start) | [`Family::t_ss`] |
//! | T_sm(d) = σ̄ T_ms(d) | density of its free optical depth | [`Family::t_sm`] |
//!
//! σ̄ = 1/∫₀^∞ T_ms is the reciprocal mean free optical depth ([`Family::sigma_bar`]), the
//! normalization that makes T_ss a survival and T_sm = −T_ss′ its density. Free optical depths
//! are sampled from T_mm ([`Family::sample_medium`]) or T_sm ([`Family::sample_surface`]) from
//! the uniforms given. The shape of the families is Tungsten's (Bitterli's renderer, the
//! paper's implementation); they are written here from their definitions.
//!
//! Scene files write a family as Tungsten's scenes do (`[medium.transmittance]`):
//!
//! ```toml
//! [medium]
//! framework = "optical-depth"
//! [medium.transmittance]
//! type = "double_exponential"
//! sigma_a = 1.0
//! sigma_b = 10.0
//! ```
//!
//! | `type` | parameters (default) | T_ms(d) | σ̄ |
//! |---|---|---|---|
//! | `exponential` | — | e^{−d} | 1 |
//! | `erlang` | `rate` λ > 0 (5) | (1 + λd) e^{−λd} (Erlang k = 2) | λ/2 |
//! | `davis` | `alpha` α > 0 (1.1) | (1 + d/α)^{−(α+1)} | 1 |
//! | `davis_weinstein` | `h` ∈ (½, 1] (0.75), `c` > 0 (1) | T_sm (below) | 1 |
//! | `linear` | `max_t` m > 0 (1) | 1 for d < m, else 0 (T_ss = 1 − d/m) | 1/m |
//! | `quadratic` | `max_t` m > 0 (0.75) | 1 − d/m on [0, m] (T_ss = (1 − d/m)²) | 2/m |
//! | `double_exponential` | `sigma_a` a > 0 (0.5), `sigma_b` b > 0 (10) | (a e^{−ad} + b e^{−bd})/(a + b) | (a + b)/2 |
//! | `pulse` | `min` a ≥ 0 (0), `max` b > a (1), `num_pulses` n ≥ 1 (4) | n equal atoms at a + (k + ½)(b − a)/n | 2/(a + b) |
//! | `interpolated` | `tr_a` (linear), `tr_b` (erlang), `ratio` r ∈ [0, 1] (0.5) | (1 − r) T_ms,a + r T_ms,b | 1/((1 − r)/σ̄_a + r/σ̄_b) |
//!
//! Davis–Weinstein: T_ss(d) = (1 + d/α(d))^{−α(d)} with α(d) = d^{1−β}/c^{1+β}, β = 2h − 1.
//! With x = d/α(d) = d^β c^{1+β}, T_ss = e^{−f}, f(d) = d ln(1 + x)/x, and
//! T_sm = T_ms = f′ e^{−f}, T_mm = (f′² − f″) e^{−f}, f′ = (1 − β) ln(1 + x)/x + β/(1 + x).
//! h = ½ is excluded: there x = c is constant, T_ss is exponential of rate ln(1 + c)/c, σ̄ is
//! not 1 and T_sm(0) ≠ 1 (Tungsten accepts it with σ̄ = 1 regardless).
//!
//! Two places where Kiri departs from Tungsten's code, each to keep a pdf and its sampler the
//! same distribution: `pulse` takes σ̄ = 1/mean = 2/(a + b) (Tungsten's 2/(b − a) is right only
//! for its default a = 0), and `interpolated` samples its surface law choosing `tr_b` with
//! probability r σ̄/σ̄_b (Tungsten chooses with r, which is the mixture T_sm only when
//! σ̄_a = σ̄_b). `davis` accepts any α > 0 (its σ̄ is 1 for all of them); Tungsten clamps to
//! α > 1. `linear` and `pulse` sample medium flights from atoms: their T_mm has no density
//! ([`Family::is_dirac`]) and [`Family::t_mm`] returns the density of the continuous part, 0.
//!
//! Everything is evaluated in f64: a family is looked at once per flight and per shadow ray,
//! never per collision, and its sampled depths feed an f64 accumulation of optical depth.

use serde::{Deserialize, Serialize};

use crate::closed_set::ClosedSet;

/// Which framework a medium's free paths follow (`[medium] framework = "…"`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Framework {
    /// `age` (default): the seed paper's σ(τ(x), s), the law `[medium.model]` names, with its
    /// `first_flight` convention.
    #[default]
    Age,
    /// `optical-depth`: Bitterli et al. 2018's — the density is σ_t(x), and the family
    /// `[medium.transmittance]` names says how flights survive its optical depth.
    OpticalDepth,
}

impl ClosedSet for Framework {
    const WHAT: &'static str = "framework";
    const VARIANTS: &'static [Self] = &[Framework::Age, Framework::OpticalDepth];

    fn name(self) -> &'static str {
        match self {
            Framework::Age => "age",
            Framework::OpticalDepth => "optical-depth",
        }
    }

    fn help(self) -> &'static str {
        match self {
            Framework::Age => "The seed paper's σ(τ(x), s), with the law [medium.model] names",
            Framework::OpticalDepth => {
                "Bitterli et al. 2018's: flights survive the optical depth of σ_t(x) as the family \
                 [medium.transmittance] names says"
            }
        }
    }
}

crate::closed_set_traits!(Framework);

/// A transmittance family of Bitterli et al. 2018, as `[medium.transmittance]` writes it (the
/// module doc's table gives each one's parameters and laws).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Family {
    /// `exponential`: the classic medium, T = e^{−d} for every pair of ends.
    Exponential,
    /// `erlang`: medium free optical depths Erlang(k = 2, `rate`) distributed.
    Erlang {
        /// Rate λ > 0 (per unit optical depth).
        #[serde(default = "default_erlang_rate")]
        rate: f32,
    },
    /// `davis`: T_ss = (1 + d/α)^{−α}, positively correlated (clustered) particles.
    Davis {
        /// Shape α > 0.
        #[serde(default = "default_davis_alpha")]
        alpha: f32,
    },
    /// `davis_weinstein`: Davis with a shape α(d) that depends on the optical depth.
    DavisWeinstein {
        /// Hurst exponent h ∈ (½, 1].
        #[serde(default = "default_dw_h")]
        h: f32,
        /// Scale c > 0.
        #[serde(default = "default_dw_c")]
        c: f32,
    },
    /// `linear`: T_ss falls linearly to 0 at `max_t`; every medium flight has depth `max_t`.
    Linear {
        /// Largest free optical depth m > 0.
        #[serde(default = "default_linear_max_t")]
        max_t: f32,
    },
    /// `quadratic`: T_ss = (1 − d/m)², medium flights uniform on [0, m].
    Quadratic {
        /// Largest free optical depth m > 0.
        #[serde(default = "default_quadratic_max_t")]
        max_t: f32,
    },
    /// `double_exponential`: T_ss the average of two exponentials.
    DoubleExponential {
        /// First rate a > 0.
        #[serde(default = "default_de_a")]
        sigma_a: f32,
        /// Second rate b > 0.
        #[serde(default = "default_de_b")]
        sigma_b: f32,
    },
    /// `pulse`: medium flights take one of `num_pulses` depths, equally likely.
    Pulse {
        /// Start a ≥ 0 of the range the atoms are spread over.
        #[serde(default)]
        min: f32,
        /// End b > a.
        #[serde(default = "default_pulse_max")]
        max: f32,
        /// Number n ≥ 1 of atoms.
        #[serde(default = "default_pulse_n")]
        num_pulses: u32,
    },
    /// `interpolated`: the mixture of two families' medium laws, (1 − r) A + r B.
    Interpolated {
        /// Family A (weight 1 − r).
        #[serde(default = "default_tr_a")]
        tr_a: Box<Family>,
        /// Family B (weight r).
        #[serde(default = "default_tr_b")]
        tr_b: Box<Family>,
        /// Weight r ∈ [0, 1] of B.
        #[serde(default = "default_ratio")]
        ratio: f32,
    },
}

fn default_erlang_rate() -> f32 {
    5.0
}
fn default_davis_alpha() -> f32 {
    1.1
}
fn default_dw_h() -> f32 {
    0.75
}
fn default_dw_c() -> f32 {
    1.0
}
fn default_linear_max_t() -> f32 {
    1.0
}
fn default_quadratic_max_t() -> f32 {
    0.75
}
fn default_de_a() -> f32 {
    0.5
}
fn default_de_b() -> f32 {
    10.0
}
fn default_pulse_max() -> f32 {
    1.0
}
fn default_pulse_n() -> u32 {
    4
}
fn default_tr_a() -> Box<Family> {
    Box::new(Family::Linear { max_t: default_linear_max_t() })
}
fn default_tr_b() -> Box<Family> {
    Box::new(Family::Erlang { rate: default_erlang_rate() })
}
fn default_ratio() -> f32 {
    0.5
}

/// What is wrong with a family's parameters: the family, the parameter and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("transmittance '{family}': {parameter} {problem}, got {value}")]
pub struct FamilyError {
    /// The family's `type`.
    pub family: &'static str,
    /// The parameter's key.
    pub parameter: &'static str,
    /// What it must be.
    pub problem: &'static str,
    /// What it was.
    pub value: f64,
}

/// Which end of a flight is correlated with the particles: decides which survival applies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlightEnd {
    /// At a real scattering event in the medium.
    Medium,
    /// At a surface, the camera, a light, or anything else uncorrelated with the particles.
    Surface,
}

/// Below this x the series of ln(1 + x)/x and its derivative replace the closed forms, which
/// cancel there (Davis–Weinstein).
const SERIES_X: f64 = 1e-4;

impl Family {
    /// The family's `type` name.
    pub fn name(&self) -> &'static str {
        match self {
            Family::Exponential => "exponential",
            Family::Erlang { .. } => "erlang",
            Family::Davis { .. } => "davis",
            Family::DavisWeinstein { .. } => "davis_weinstein",
            Family::Linear { .. } => "linear",
            Family::Quadratic { .. } => "quadratic",
            Family::DoubleExponential { .. } => "double_exponential",
            Family::Pulse { .. } => "pulse",
            Family::Interpolated { .. } => "interpolated",
        }
    }

    /// Checks the parameters (the module doc's table says the valid ranges).
    pub fn validate(&self) -> Result<(), FamilyError> {
        let family = self.name();
        let check = |ok: bool, parameter, problem, value: f32| {
            if ok { Ok(()) } else { Err(FamilyError { family, parameter, problem, value: value as f64 }) }
        };
        let positive =
            |parameter, v: f32| check(v.is_finite() && v > 0.0, parameter, "must be finite and > 0", v);
        match self {
            Family::Exponential => Ok(()),
            Family::Erlang { rate } => positive("rate", *rate),
            Family::Davis { alpha } => positive("alpha", *alpha),
            Family::DavisWeinstein { h, c } => {
                check(*h > 0.5 && *h <= 1.0, "h", "must be in (0.5, 1]", *h)?;
                positive("c", *c)
            }
            Family::Linear { max_t } | Family::Quadratic { max_t } => positive("max_t", *max_t),
            Family::DoubleExponential { sigma_a, sigma_b } => {
                positive("sigma_a", *sigma_a)?;
                positive("sigma_b", *sigma_b)
            }
            Family::Pulse { min, max, num_pulses } => {
                check(min.is_finite() && *min >= 0.0, "min", "must be finite and >= 0", *min)?;
                check(max.is_finite() && max > min, "max", "must be finite and > min", *max)?;
                check(*num_pulses >= 1, "num_pulses", "must be >= 1", *num_pulses as f32)
            }
            Family::Interpolated { tr_a, tr_b, ratio } => {
                tr_a.validate()?;
                tr_b.validate()?;
                check((0.0..=1.0).contains(ratio), "ratio", "must be in [0, 1]", *ratio)
            }
        }
    }

    /// σ̄ = 1/∫₀^∞ T_ms: the reciprocal mean free optical depth of medium flights.
    pub fn sigma_bar(&self) -> f64 {
        match self {
            Family::Exponential | Family::Davis { .. } | Family::DavisWeinstein { .. } => 1.0,
            Family::Erlang { rate } => *rate as f64 / 2.0,
            Family::Linear { max_t } => 1.0 / *max_t as f64,
            Family::Quadratic { max_t } => 2.0 / *max_t as f64,
            Family::DoubleExponential { sigma_a, sigma_b } => (*sigma_a as f64 + *sigma_b as f64) / 2.0,
            Family::Pulse { min, max, .. } => 2.0 / (*min as f64 + *max as f64),
            Family::Interpolated { tr_a, tr_b, ratio } => {
                let r = *ratio as f64;
                1.0 / ((1.0 - r) / tr_a.sigma_bar() + r / tr_b.sigma_bar())
            }
        }
    }

    /// Whether medium flights have atoms (T_mm is, or holds, a sum of Dirac deltas).
    pub fn is_dirac(&self) -> bool {
        match self {
            Family::Linear { .. } | Family::Pulse { .. } => true,
            Family::Interpolated { tr_a, tr_b, ratio } => {
                (*ratio < 1.0 && tr_a.is_dirac()) || (*ratio > 0.0 && tr_b.is_dirac())
            }
            _ => false,
        }
    }

    /// T_ms(d): the probability that a flight from a scattering event travels past optical
    /// depth d ≥ 0 (medium → surface; also surface → medium, by reciprocity, T_sm/σ̄).
    pub fn t_ms(&self, d: f64) -> f64 {
        match self {
            Family::Exponential => (-d).exp(),
            Family::Erlang { rate } => {
                let ld = *rate as f64 * d;
                (1.0 + ld) * (-ld).exp()
            }
            Family::Davis { alpha } => {
                let a = *alpha as f64;
                (-(a + 1.0) * (d / a).ln_1p()).exp()
            }
            Family::DavisWeinstein { h, c } => {
                let (f, f1, _) = dw_f(*h as f64, *c as f64, d);
                f1 * (-f).exp()
            }
            Family::Linear { max_t } => {
                if d < *max_t as f64 {
                    1.0
                } else {
                    0.0
                }
            }
            Family::Quadratic { max_t } => (1.0 - d / *max_t as f64).max(0.0),
            Family::DoubleExponential { sigma_a, sigma_b } => {
                let (a, b) = (*sigma_a as f64, *sigma_b as f64);
                (a * (-a * d).exp() + b * (-b * d).exp()) / (a + b)
            }
            Family::Pulse { min, max, num_pulses } => {
                let n = *num_pulses as f64;
                1.0 - pulses_at_or_before(*min as f64, *max as f64, *num_pulses, d) as f64 / n
            }
            Family::Interpolated { tr_a, tr_b, ratio } => {
                let r = *ratio as f64;
                (1.0 - r) * tr_a.t_ms(d) + r * tr_b.t_ms(d)
            }
        }
    }

    /// T_mm(d) = −T_ms′(d): the density of a medium flight's free optical depth (its
    /// continuous part; atoms, see [`is_dirac`](Self::is_dirac), are left out).
    pub fn t_mm(&self, d: f64) -> f64 {
        match self {
            Family::Exponential => (-d).exp(),
            Family::Erlang { rate } => {
                let l = *rate as f64;
                l * l * d * (-l * d).exp()
            }
            Family::Davis { alpha } => {
                let a = *alpha as f64;
                (1.0 + 1.0 / a) * (-(a + 2.0) * (d / a).ln_1p()).exp()
            }
            Family::DavisWeinstein { h, c } => {
                let (f, f1, f2) = dw_f(*h as f64, *c as f64, d);
                (f1 * f1 - f2) * (-f).exp()
            }
            Family::Linear { .. } | Family::Pulse { .. } => 0.0,
            Family::Quadratic { max_t } => {
                let m = *max_t as f64;
                if d <= m { 1.0 / m } else { 0.0 }
            }
            Family::DoubleExponential { sigma_a, sigma_b } => {
                let (a, b) = (*sigma_a as f64, *sigma_b as f64);
                (a * a * (-a * d).exp() + b * b * (-b * d).exp()) / (a + b)
            }
            Family::Interpolated { tr_a, tr_b, ratio } => {
                let r = *ratio as f64;
                (1.0 - r) * tr_a.t_mm(d) + r * tr_b.t_mm(d)
            }
        }
    }

    /// T_ss(d) = σ̄ ∫_d^∞ T_ms: the probability that a flight from a surface (or the camera)
    /// travels past optical depth d ≥ 0 — the uncorrelated survival.
    pub fn t_ss(&self, d: f64) -> f64 {
        match self {
            Family::Exponential => (-d).exp(),
            Family::Erlang { rate } => {
                let ld = *rate as f64 * d;
                (1.0 + ld / 2.0) * (-ld).exp()
            }
            Family::Davis { alpha } => {
                let a = *alpha as f64;
                (-a * (d / a).ln_1p()).exp()
            }
            Family::DavisWeinstein { h, c } => (-dw_f(*h as f64, *c as f64, d).0).exp(),
            Family::Linear { max_t } => (1.0 - d / *max_t as f64).max(0.0),
            Family::Quadratic { max_t } => {
                let x = (1.0 - d / *max_t as f64).max(0.0);
                x * x
            }
            Family::DoubleExponential { sigma_a, sigma_b } => {
                let (a, b) = (*sigma_a as f64, *sigma_b as f64);
                0.5 * ((-a * d).exp() + (-b * d).exp())
            }
            Family::Pulse { min, max, num_pulses } => {
                let sb = self.sigma_bar();
                (1.0 - sb * pulse_integral(*min as f64, *max as f64, *num_pulses, d)).max(0.0)
            }
            Family::Interpolated { tr_a, tr_b, ratio } => {
                let r = *ratio as f64;
                self.sigma_bar()
                    * ((1.0 - r) * tr_a.t_ss(d) / tr_a.sigma_bar() + r * tr_b.t_ss(d) / tr_b.sigma_bar())
            }
        }
    }

    /// T_sm(d) = σ̄ T_ms(d) = −T_ss′(d): the density of a surface flight's free optical depth.
    pub fn t_sm(&self, d: f64) -> f64 {
        self.sigma_bar() * self.t_ms(d)
    }

    /// The survival of a flight that starts at `start` past optical depth d, ending at a
    /// surface (or anywhere uncorrelated): T_ss or T_ms.
    pub fn survival(&self, start: FlightEnd, d: f64) -> f64 {
        match start {
            FlightEnd::Surface => self.t_ss(d),
            FlightEnd::Medium => self.t_ms(d),
        }
    }

    /// Samples a free optical depth from `start`: [`sample_surface`](Self::sample_surface) or
    /// [`sample_medium`](Self::sample_medium).
    pub fn sample(&self, start: FlightEnd, u: [f32; 2]) -> f64 {
        match start {
            FlightEnd::Surface => self.sample_surface(u),
            FlightEnd::Medium => self.sample_medium(u),
        }
    }

    /// A free optical depth of a flight from a scattering event, distributed with survival T_ms,
    /// from two uniforms in [0, 1) (families that need one use `u[0]`).
    pub fn sample_medium(&self, u: [f32; 2]) -> f64 {
        let (u0, u1) = (u[0] as f64, u[1] as f64);
        match self {
            Family::Exponential => -(-u0).ln_1p(),
            // Erlang k = 2: the sum of two rate-λ exponentials.
            Family::Erlang { rate } => -((-u0).ln_1p() + (-u1).ln_1p()) / *rate as f64,
            Family::Davis { alpha } => {
                let a = *alpha as f64;
                a * ((-(-u0).ln_1p() / (a + 1.0)).exp_m1())
            }
            Family::DavisWeinstein { h, c } => {
                let (h, c) = (*h as f64, *c as f64);
                // Solve −ln T_ms(d) = f − ln f′ = −ln(1 − u): increasing, since T_mm ≥ 0.
                solve_increasing(-(-u0).ln_1p(), |d| {
                    let (f, f1, _) = dw_f(h, c, d);
                    f - f1.ln()
                })
            }
            Family::Linear { max_t } => *max_t as f64,
            Family::Quadratic { max_t } => *max_t as f64 * u0,
            Family::DoubleExponential { sigma_a, sigma_b } => {
                let (a, b) = (*sigma_a as f64, *sigma_b as f64);
                // Mixture of Exp(a), weight a/(a + b), and Exp(b).
                let e = -(-u1).ln_1p();
                if u0 * (a + b) < a { e / a } else { e / b }
            }
            Family::Pulse { min, max, num_pulses } => {
                let n = *num_pulses;
                let k = ((u0 * n as f64) as u32).min(n - 1);
                pulse_atom(*min as f64, *max as f64, n, k)
            }
            Family::Interpolated { tr_a, tr_b, ratio } => {
                let (pick_b, u0) = split(u0, 1.0 - *ratio as f64);
                let u = [u0 as f32, u[1]];
                if pick_b { tr_b.sample_medium(u) } else { tr_a.sample_medium(u) }
            }
        }
    }

    /// A free optical depth of a flight from a surface (or the camera), distributed with
    /// survival T_ss, from two uniforms in [0, 1).
    pub fn sample_surface(&self, u: [f32; 2]) -> f64 {
        let (u0, u1) = (u[0] as f64, u[1] as f64);
        match self {
            Family::Exponential => -(-u0).ln_1p(),
            Family::Erlang { rate } => {
                // T_sm = ½ Exp(λ) + ½ Erlang(2, λ).
                let (second, u0) = split(u0, 0.5);
                let e = -(-u0).ln_1p() - if second { (-u1).ln_1p() } else { 0.0 };
                e / *rate as f64
            }
            Family::Davis { alpha } => {
                let a = *alpha as f64;
                a * ((-(-u0).ln_1p() / a).exp_m1())
            }
            Family::DavisWeinstein { h, c } => {
                let (h, c) = (*h as f64, *c as f64);
                solve_increasing(-(-u0).ln_1p(), |d| dw_f(h, c, d).0)
            }
            Family::Linear { max_t } => *max_t as f64 * u0,
            Family::Quadratic { max_t } => *max_t as f64 * (1.0 - (1.0 - u0).sqrt()),
            Family::DoubleExponential { sigma_a, sigma_b } => {
                let e = -(-u1).ln_1p();
                if u0 < 0.5 { e / *sigma_a as f64 } else { e / *sigma_b as f64 }
            }
            Family::Pulse { min, max, num_pulses } => {
                sample_pulse_surface(*min as f64, *max as f64, *num_pulses, self.sigma_bar(), u0)
            }
            Family::Interpolated { tr_a, tr_b, ratio } => {
                // T_sm = σ̄ ((1 − r) T_ms,a + r T_ms,b) = (1 − r)σ̄/σ̄_a T_sm,a + r σ̄/σ̄_b T_sm,b.
                let w_a = (1.0 - *ratio as f64) * self.sigma_bar() / tr_a.sigma_bar();
                let (pick_b, u0) = split(u0, w_a);
                let u = [u0 as f32, u[1]];
                if pick_b { tr_b.sample_surface(u) } else { tr_a.sample_surface(u) }
            }
        }
    }
}

/// Splits a uniform at `p`: (u ≥ p, u rescaled to [0, 1) on its side), so one number both
/// picks a branch and samples it.
fn split(u: f64, p: f64) -> (bool, f64) {
    if u < p { (false, u / p) } else { (true, ((u - p) / (1.0 - p)).min(1.0 - f64::EPSILON)) }
}

/// The k-th atom a + (k + ½)(b − a)/n of `pulse`.
fn pulse_atom(a: f64, b: f64, n: u32, k: u32) -> f64 {
    a + (k as f64 + 0.5) * (b - a) / n as f64
}

/// How many atoms of `pulse` lie at or before d (so T_ms(d) = 1 − that/n = P(D > d)).
fn pulses_at_or_before(a: f64, b: f64, n: u32, d: f64) -> u32 {
    (0..n).take_while(|&k| pulse_atom(a, b, n, k) <= d).count() as u32
}

/// ∫₀^d T_ms of `pulse`: a staircase that steps down by 1/n at each atom.
fn pulse_integral(a: f64, b: f64, n: u32, d: f64) -> f64 {
    let mut acc = 0.0;
    let mut x0 = 0.0;
    for k in 0..=n {
        let height = 1.0 - k as f64 / n as f64;
        let x1 = if k < n { pulse_atom(a, b, n, k) } else { f64::INFINITY };
        if d <= x1 {
            return acc + height * (d - x0);
        }
        acc += height * (x1 - x0);
        x0 = x1;
    }
    acc
}

/// Inverts the staircase density σ̄ T_ms of `pulse` at `u`: walk the steps, then linearly.
fn sample_pulse_surface(a: f64, b: f64, n: u32, sigma_bar: f64, u: f64) -> f64 {
    let mut left = u / sigma_bar; // area still to cover, in units of ∫T_ms
    let mut x0 = 0.0;
    for k in 0..n {
        let height = 1.0 - k as f64 / n as f64;
        let x1 = pulse_atom(a, b, n, k);
        let area = height * (x1 - x0);
        if left < area {
            return x0 + left / height;
        }
        left -= area;
        x0 = x1;
    }
    // Only rounding of u near 1 gets here: the last atom is where the density ends.
    x0
}

/// Davis–Weinstein's exponent f(d) = −ln T_ss(d) and its first two derivatives (module doc).
fn dw_f(h: f64, c: f64, d: f64) -> (f64, f64, f64) {
    let beta = 2.0 * h - 1.0;
    if d <= 0.0 {
        // f(0) = 0, f′(0) = 1 for β > 0; f″ diverges as d^{β−1} (T_mm is integrable there).
        return (0.0, 1.0, if beta < 1.0 { f64::NEG_INFINITY } else { -c * c });
    }
    let x = d.powf(beta) * c.powf(1.0 + beta);
    // L(x) = ln(1 + x)/x and L′(x) = (x/(1 + x) − ln(1 + x))/x².
    let (l, l1) = if x < SERIES_X {
        (1.0 - x / 2.0 + x * x / 3.0, -0.5 + 2.0 * x / 3.0 - 0.75 * x * x)
    } else {
        let ln = x.ln_1p();
        (ln / x, (x / (1.0 + x) - ln) / (x * x))
    };
    let f = d * l;
    let f1 = (1.0 - beta) * l + beta / (1.0 + x);
    let f2 = beta * x / d * ((1.0 - beta) * l1 - beta / ((1.0 + x) * (1.0 + x)));
    (f, f1, f2)
}

/// The d ≥ 0 with g(d) = `target` for an increasing g with g(0) = 0: bracket by doubling, then
/// bisect to the resolution of f64 (these families are sampled off the hot loop).
fn solve_increasing(target: f64, g: impl Fn(f64) -> f64) -> f64 {
    if target <= 0.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while g(hi) < target {
        lo = hi;
        hi *= 2.0;
        if hi > 1e300 {
            return f64::INFINITY;
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if g(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::sampler::Sampler;
    use crate::stats::{TestFamily, ks_test};

    /// One family of every type, with parameters away from the defaults where that tests more
    /// (Tungsten's example scene's own four among them).
    pub(crate) fn every_family() -> Vec<Family> {
        vec![
            Family::Exponential,
            Family::Erlang { rate: 2.0 },
            Family::Davis { alpha: 0.7 },
            Family::Davis { alpha: 2.0 },
            Family::DavisWeinstein { h: 0.75, c: 1.0 },
            Family::DavisWeinstein { h: 1.0, c: 0.8 },
            Family::Linear { max_t: 0.75 },
            Family::Quadratic { max_t: 0.75 },
            Family::DoubleExponential { sigma_a: 1.0, sigma_b: 10.0 },
            Family::Pulse { min: 0.0, max: 1.0, num_pulses: 4 },
            Family::Pulse { min: 0.5, max: 2.0, num_pulses: 3 },
            Family::Interpolated {
                tr_a: Box::new(Family::Erlang { rate: 3.0 }),
                tr_b: Box::new(Family::Davis { alpha: 2.0 }),
                ratio: 0.3,
            },
            Family::Interpolated { tr_a: default_tr_a(), tr_b: default_tr_b(), ratio: 0.5 },
        ]
    }

    /// ∫₀^`upto` g by the midpoint rule in x = √d (d = x², dd = 2x dx), which tames the
    /// integrable d^{β−1} singularity of Davis–Weinstein's T_mm at 0.
    fn integral(g: impl Fn(f64) -> f64, upto: f64) -> f64 {
        let n = 400_000;
        let h = upto.sqrt() / n as f64;
        (0..n).map(|i| (i as f64 + 0.5) * h).map(|x| g(x * x) * 2.0 * x * h).sum()
    }

    #[test]
    fn survivals_start_at_one_and_densities_integrate_them() {
        for f in every_family() {
            f.validate().unwrap();
            assert!((f.t_ss(0.0) - 1.0).abs() < 1e-12, "{f:?}");
            assert!((f.t_ms(0.0) - 1.0).abs() < 1e-12, "{f:?}");
            // σ̄ ∫ T_ms = 1 (the mean free optical depth is 1/σ̄), where the tail past 40 is
            // negligible (not Davis's heavy one).
            if f.t_ms(40.0) < 1e-9 {
                let mean = integral(|d| f.t_ms(d), 40.0);
                assert!(
                    (mean * f.sigma_bar() - 1.0).abs() < 1e-3,
                    "{f:?}: σ̄ ∫T_ms = {}",
                    mean * f.sigma_bar()
                );
            }
            // T_ss(d) = 1 − ∫₀^d T_sm, and, without atoms, T_ms(d) = 1 − ∫₀^d T_mm.
            for d in [0.1, 0.4, 0.9, 2.5] {
                let ss = 1.0 - integral(|x| f.t_sm(x), d);
                assert!((ss - f.t_ss(d)).abs() < 1e-3, "{f:?} at {d}: {ss} vs {}", f.t_ss(d));
                if !f.is_dirac() {
                    let ms = 1.0 - integral(|x| f.t_mm(x), d);
                    assert!((ms - f.t_ms(d)).abs() < 1e-3, "{f:?} at {d}: {ms} vs {}", f.t_ms(d));
                }
            }
        }
    }

    #[test]
    fn bad_parameters_name_the_key() {
        let bad = [
            (Family::Erlang { rate: 0.0 }, "rate"),
            (Family::Davis { alpha: -1.0 }, "alpha"),
            (Family::DavisWeinstein { h: 0.5, c: 1.0 }, "h"),
            (Family::DavisWeinstein { h: 0.8, c: f32::NAN }, "c"),
            (Family::Linear { max_t: 0.0 }, "max_t"),
            (Family::Quadratic { max_t: f32::INFINITY }, "max_t"),
            (Family::DoubleExponential { sigma_a: 1.0, sigma_b: -2.0 }, "sigma_b"),
            (Family::Pulse { min: 1.0, max: 1.0, num_pulses: 4 }, "max"),
            (Family::Pulse { min: 0.0, max: 1.0, num_pulses: 0 }, "num_pulses"),
            (Family::Interpolated { tr_a: default_tr_a(), tr_b: default_tr_b(), ratio: 1.5 }, "ratio"),
            (
                Family::Interpolated {
                    tr_a: Box::new(Family::Linear { max_t: -1.0 }),
                    tr_b: default_tr_b(),
                    ratio: 0.5,
                },
                "max_t",
            ),
        ];
        for (f, key) in bad {
            let e = f.validate().unwrap_err();
            assert_eq!(e.parameter, key, "{f:?}");
            assert!(e.to_string().contains(key));
        }
    }

    #[test]
    fn scene_file_names_are_tungstens() {
        let f: Family = toml::from_str("type = \"pulse\"\nmin = 0.0\nmax = 2.0\nnum_pulses = 3").unwrap();
        assert_eq!(f, Family::Pulse { min: 0.0, max: 2.0, num_pulses: 3 });
        let f: Family = toml::from_str(
            "type = \"interpolated\"\nratio = 0.25\n[tr_a]\ntype = \"davis\"\nalpha = 3\n[tr_b]\ntype = \"exponential\"",
        )
        .unwrap();
        assert_eq!(f.name(), "interpolated");
        assert!(toml::from_str::<Family>("type = \"linear\"\nmax = 1.0").is_err(), "a typo is an error");
    }

    /// The randomized probability integral transform of a sample x with survival S: U uniform
    /// on [1 − S(x⁻), 1 − S(x)], exactly Uniform(0, 1) for any distribution, atoms included.
    /// The left limit is read a relative 10⁻⁹ before x (atoms are sampled exactly).
    pub(crate) fn pit(survival: impl Fn(f64) -> f64, x: f64, v: f64, rel: f64) -> f64 {
        let lo = 1.0 - survival(x * (1.0 - rel) - rel);
        let hi = 1.0 - survival(x * (1.0 + rel) + rel);
        lo + v * (hi - lo)
    }

    /// KS of sampled free optical depths against T_ss and T_ms for every family (fixed seed,
    /// family-wise false-alarm rate 1%, Šidák-corrected over both ends of every family).
    #[test]
    fn sampled_optical_depths_follow_their_survivals() {
        const N: usize = 40_000;
        let families = every_family();
        let mut fam = TestFamily::new(0.01, 2 * families.len());
        for (i, f) in families.iter().enumerate() {
            for start in [FlightEnd::Surface, FlightEnd::Medium] {
                let mut sampler = Sampler::new(31, i as u64, start as u64);
                let mut u: Vec<f64> = (0..N)
                    .map(|_| {
                        let d = f.sample(start, sampler.next_2d());
                        assert!(d >= 0.0 && d.is_finite(), "{f:?} {start:?}: {d}");
                        pit(|x| f.survival(start, x.max(0.0)), d, sampler.next_f32() as f64, 1e-9)
                    })
                    .collect();
                let r = ks_test(&mut u, |x| x.clamp(0.0, 1.0));
                fam.check(&format!("{} {:?} {start:?} (D = {:.4})", f.name(), f, r.statistic), r.p_value);
            }
        }
        fam.finish();
    }

    /// The test has power: Tungsten's interpolated surface sampler (choose B with probability
    /// r, not r σ̄/σ̄_b) is a different distribution when σ̄_a ≠ σ̄_b, and KS sees it.
    #[test]
    fn ks_tells_the_naive_interpolated_surface_sampler_apart() {
        let f = Family::Interpolated {
            tr_a: Box::new(Family::Erlang { rate: 6.0 }),
            tr_b: Box::new(Family::Exponential),
            ratio: 0.5,
        };
        let Family::Interpolated { tr_a, tr_b, .. } = &f else { unreachable!() };
        let mut sampler = Sampler::new(5, 0, 0);
        let mut u: Vec<f64> = (0..40_000)
            .map(|_| {
                let v = sampler.next_2d();
                let d = if v[0] < 0.5 {
                    tr_a.sample_surface([v[0] * 2.0, v[1]])
                } else {
                    tr_b.sample_surface([v[0] * 2.0 - 1.0, v[1]])
                };
                1.0 - f.t_ss(d)
            })
            .collect();
        let r = ks_test(&mut u, |x| x.clamp(0.0, 1.0));
        assert!(r.p_value < 1e-6, "p = {}", r.p_value);
    }
}
