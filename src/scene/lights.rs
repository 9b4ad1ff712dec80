//! The world's lights in one list — the environment, analytic lights (point, spot, sun) and
//! emitting shapes — and the choice among them for next-event estimation: in proportion to
//! power (luminance), by alias table, so a dim fill light costs few shadow rays and a bright
//! one many. The densities returned for MIS include the choice's probability.

use crate::color::{Rgb, luminance};
use crate::geometry::Vec3;
use crate::light::{AnalyticLight, Light, LightSelector};
use crate::shape::Shapes;

/// One light of the world.
#[derive(Clone, Debug)]
pub enum SceneLight {
    /// The scene's environment ([`super::Scene::environment`]).
    Environment,
    /// A point, spot or directional light.
    Analytic(AnalyticLight),
    /// A diffuse emitter on shape `shape`: radiance `radiance` leaving its front side (the
    /// side its normal points to), or both sides when `two_sided`.
    Area {
        /// Index of the shape.
        shape: u32,
        /// Emitted radiance (W m⁻² sr⁻¹).
        radiance: Rgb,
        /// Whether the back side emits too.
        two_sided: bool,
    },
}

impl SceneLight {
    /// Radiance an area emitter sends in direction `w` (unit, away from the surface) from a
    /// point with normal `n`.
    #[inline]
    pub fn area_radiance(radiance: Rgb, two_sided: bool, n: Vec3, w: Vec3) -> Rgb {
        if two_sided || n.dot(w) > 0.0 { radiance } else { Rgb::ZERO }
    }
}

/// A light sampled from a point: where to send the shadow ray and what it brings back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSampleAt {
    /// Unit direction towards the light.
    pub wi: Vec3,
    /// What arrives along −wi: radiance for area and environment lights and a sun disc;
    /// intensity/dist² or irradiance for delta lights.
    pub radiance: Rgb,
    /// Density of `wi` per solid angle times the light's selection probability; for a delta
    /// light, the selection probability alone.
    pub pdf: f32,
    /// Distance to the light (∞ for the environment and directional lights).
    pub dist: f32,
    /// Whether the light is a delta distribution (no MIS weight).
    pub delta: bool,
    /// A point on an emitting surface, if the light is one (the shadow ray stops short of it).
    pub point: Option<Vec3>,
}

/// The lights and their selection table.
#[derive(Clone, Debug)]
pub struct Lights {
    list: Vec<SceneLight>,
    selector: LightSelector,
    environment: Option<usize>,
}

impl Lights {
    /// `list` with selection probabilities proportional to `powers` (luminance, W).
    pub fn new(list: Vec<SceneLight>, powers: &[f32]) -> Self {
        assert_eq!(list.len(), powers.len());
        let environment = list.iter().position(|l| matches!(l, SceneLight::Environment));
        Self { selector: LightSelector::new(powers), list, environment }
    }

    /// The lights.
    pub fn list(&self) -> &[SceneLight] {
        &self.list
    }

    /// Number of lights.
    pub fn len(&self) -> usize {
        self.list.len()
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// Probability of choosing light `i`. One light is chosen with probability 1 without a
    /// table lookup (and without using up a random number: the one-light scenes of before
    /// surfaces render bit for bit as they did).
    #[inline]
    pub fn pmf(&self, i: usize) -> f32 {
        if self.list.len() == 1 { 1.0 } else { self.selector.pmf(i) }
    }

    /// The selection probability of the environment (0 without one).
    #[inline]
    pub fn environment_pmf(&self) -> f32 {
        self.environment.map_or(0.0, |i| self.pmf(i))
    }

    /// Chooses a light with `u[0]` (remapped for reuse) and samples it from `p` with `u`.
    #[inline]
    pub fn sample(
        &self,
        environment: Option<&Light>,
        shapes: &Shapes,
        p: Vec3,
        u: [f32; 2],
    ) -> Option<LightSampleAt> {
        let (i, pmf, u) = match self.list.len() {
            0 => return None,
            1 => (0, 1.0, u),
            _ => {
                let (i, pmf, u0) = self.selector.sample(u[0]);
                (i, pmf, [u0, u[1]])
            }
        };
        if pmf <= 0.0 {
            return None;
        }
        match &self.list[i] {
            SceneLight::Environment => {
                let ls = environment?.sample(u);
                (ls.pdf > 0.0).then_some(LightSampleAt {
                    wi: ls.wi,
                    radiance: ls.radiance,
                    pdf: ls.pdf * pmf,
                    dist: f32::INFINITY,
                    delta: false,
                    point: None,
                })
            }
            SceneLight::Analytic(l) => {
                let li = l.sample_li(p, u)?;
                (li.pdf > 0.0).then_some(LightSampleAt {
                    wi: li.wi,
                    radiance: li.radiance,
                    pdf: li.pdf * pmf,
                    dist: li.dist,
                    delta: li.delta,
                    point: None,
                })
            }
            SceneLight::Area { shape, radiance, two_sided } => {
                let s = shapes.get(*shape as usize).sample_towards(p, u)?;
                let le = SceneLight::area_radiance(*radiance, *two_sided, s.n, -s.wi);
                (s.pdf > 0.0 && le.max_element() > 0.0).then_some(LightSampleAt {
                    wi: s.wi,
                    radiance: le,
                    pdf: s.pdf * pmf,
                    dist: s.dist,
                    delta: false,
                    point: Some(s.p),
                })
            }
        }
    }

    /// Radiance from the non-delta directional lights (sun discs) in direction `d`, and their
    /// light-sampling density (times the selection probability), for a ray that escapes.
    pub fn escape(&self, p: Vec3, d: Vec3) -> (Rgb, f32) {
        let (mut l, mut pdf) = (Rgb::ZERO, 0.0);
        for (i, light) in self.list.iter().enumerate() {
            if let SceneLight::Analytic(a) = light
                && !a.is_delta()
            {
                let e = a.eval_escape(d);
                if e.max_element() > 0.0 {
                    l += e;
                    pdf += a.pdf_li(p, d) * self.pmf(i);
                }
            }
        }
        (l, pdf)
    }

    /// Whether any light is a sun disc (escaping rays must then look for it).
    pub fn has_sun_disc(&self) -> bool {
        self.list.iter().any(|l| matches!(l, SceneLight::Analytic(a) if !a.is_delta()))
    }
}

/// Power (luminance, W) of each light, for selection: `radius` is the world's bounding radius
/// (an environment or a sun delivers π r² times its irradiance onto the world).
pub fn powers(list: &[SceneLight], environment: Option<&Light>, shapes: &Shapes, radius: f32) -> Vec<f32> {
    let disc = std::f32::consts::PI * radius * radius;
    list.iter()
        .map(|l| match l {
            // Irradiance of a uniform environment of radiance L on a disc facing it is π L.
            SceneLight::Environment => {
                environment.map_or(0.0, |e| disc * std::f32::consts::PI * mean_luminance(e))
            }
            SceneLight::Analytic(a) => a.power(radius),
            SceneLight::Area { shape, radiance, two_sided } => {
                let sides = if *two_sided { 2.0 } else { 1.0 };
                sides * std::f32::consts::PI * shapes.get(*shape as usize).area() * luminance(*radiance)
            }
        })
        .collect()
}

/// The environment's mean luminance over the sphere.
fn mean_luminance(env: &Light) -> f32 {
    match env {
        Light::Constant(c) => luminance(*c),
        Light::Envmap(map) => {
            let [w, h] = map.size();
            let mut sum = 0.0f64;
            let mut weight = 0.0f64;
            // Equal-area weighting of an equirectangular image: rows by sin θ (an angular map's
            // rows are not latitudes, but a power estimate for light selection needs no more).
            for y in 0..h {
                let s = (std::f64::consts::PI * (y as f64 + 0.5) / h as f64).sin();
                for x in 0..w {
                    sum += s * luminance(map.texel(x, y)) as f64;
                    weight += s;
                }
            }
            (sum / weight.max(1e-30)) as f32
        }
    }
}
