//! Choosing one light per next-event estimate in proportion to a weight, usually its power
//! (pbrt-v4's `PowerLightSampler`, `mmp/pbrt-v4: src/pbrt/lightsamplers.h`): a 1-D alias table
//! (the slots of [`super::distribution`]), so a draw costs O(1) whatever the number of lights,
//! and leaves a fresh uniform for the light's own sampling.
//!
//! Weights are the caller's: [`super::PointLight::power`] and its siblings give Φ (W,
//! luminance), and a directional light's depends on the scene radius it is given. Mitsuba 3
//! picks emitters uniformly (`Scene::sample_emitter`, `mitsuba-renderer/mitsuba3:
//! src/render/scene.cpp`, which likewise hands the rescaled sample on); the choice changes
//! noise, never the expected image, so renders compare per pixel whatever the weights.

use super::distribution::{Slot, alias_slots, draw_by, weight};

/// A discrete distribution over lights `0..len()`, proportional to non-negative weights
/// (dimensionless: only their ratios matter), drawn in O(1) by an alias table.
#[derive(Clone, Debug)]
pub struct LightSelector {
    slots: Vec<Slot>,
    /// Probability of each light (normalised weight, or 1/n when all weights are 0).
    pmf: Vec<f32>,
}

impl LightSelector {
    /// The selector proportional to `weights`; negative, NaN and infinite weights count as 0.
    /// If every weight is 0 the choice is uniform. An empty slice gives an empty selector,
    /// which must not be [`sample`](Self::sample)d.
    pub fn new(weights: &[f32]) -> Self {
        let w: Vec<f64> = weights.iter().map(|&f| weight(f)).collect();
        let total: f64 = w.iter().sum();
        let n = w.len() as f64;
        let pmf =
            w.iter().map(|&x| if total > 0.0 { (x / total) as f32 } else { (1.0 / n) as f32 }).collect();
        Self { slots: alias_slots(&w), pmf }
    }

    /// Number of lights.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether there is no light to choose.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Chooses a light with `u ∈ [0, 1]`: its index, its probability ([`pmf`](Self::pmf) of the
    /// index, > 0), and what is left of `u` after the choice, again uniform in `[0, 1)` and
    /// independent of the index, for reuse by the light's own sampling (at about `log₂ len()`
    /// fewer bits of resolution).
    ///
    /// # Panics
    /// If the selector is empty.
    #[inline]
    pub fn sample(&self, u: f32) -> (usize, f32, f32) {
        assert!(!self.is_empty(), "LightSelector::sample: no lights to choose from");
        let (i, rest) = draw_by(self.len(), u, |k| (self.slots[k].threshold, self.slots[k].alias));
        (i, self.pmf[i], (rest as f32).min(1.0_f32.next_down()))
    }

    /// Probability of choosing light `i` (0 for an index out of range); what MIS multiplies a
    /// light's directional density by.
    #[inline]
    pub fn pmf(&self, i: usize) -> f32 {
        self.pmf.get(i).copied().unwrap_or(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::Sampler;
    use crate::stats::{TestFamily, chi2_test, ks_test};

    /// Family-wise false-alarm rate of each statistical test family in this file.
    const ALPHA: f64 = 0.01;

    /// Frequencies of `n` draws.
    fn counts(sel: &LightSelector, n: usize, seed: u64) -> Vec<f64> {
        let mut c = vec![0.0; sel.len()];
        let mut s = Sampler::new(seed, 0, 0);
        for _ in 0..n {
            let (i, p, _) = sel.sample(s.next_f32());
            assert_eq!(p, sel.pmf(i));
            c[i] += 1.0;
        }
        c
    }

    /// The exact probability of each light in the table: slot k is chosen with 1/n, then its
    /// own light with `threshold`, its alias with the rest.
    fn table_probabilities(sel: &LightSelector) -> Vec<f64> {
        let n = sel.len() as f64;
        let mut p = vec![0.0; sel.len()];
        for (k, s) in sel.slots.iter().enumerate() {
            p[k] += s.threshold / n;
            p[s.alias as usize] += (1.0 - s.threshold) / n;
        }
        p
    }

    #[test]
    fn table_and_pmf_are_the_normalised_weights() {
        let weights = [4.0_f32, 0.0, 1.0, 1e-6, 7.5, 0.0, f32::NAN, -3.0, f32::INFINITY, 2.0];
        let sel = LightSelector::new(&weights);
        let clean = |w: f32| if w.is_finite() && w > 0.0 { f64::from(w) } else { 0.0 };
        let total: f64 = weights.iter().map(|&w| clean(w)).sum();
        for (i, p) in table_probabilities(&sel).into_iter().enumerate() {
            let want = clean(weights[i]) / total;
            assert!((p - want).abs() < 1e-12, "light {i}: {p} vs {want}");
            assert!((f64::from(sel.pmf(i)) - want).abs() <= 1e-7 * want, "light {i}: pmf {}", sel.pmf(i));
            if want == 0.0 {
                assert_eq!(p, 0.0);
                assert_eq!(sel.pmf(i), 0.0);
            }
        }
        assert_eq!(sel.pmf(weights.len()), 0.0);
        assert_eq!(sel.len(), weights.len());
    }

    #[test]
    fn chi2_frequencies_follow_the_weights() {
        let cases: [&[f32]; 4] =
            [&[1.0, 2.0, 3.0, 4.0], &[0.0, 5.0, 0.0, 0.1, 1.0, 0.0], &[0.0; 5], &[1e4, 1.0, 1.0]];
        let mut fam = TestFamily::new(ALPHA, cases.len());
        for (c, w) in cases.iter().enumerate() {
            let sel = LightSelector::new(w);
            let n = 200_000;
            let observed = counts(&sel, n, 200 + c as u64);
            let total: f32 = w.iter().sum();
            let expected: Vec<f64> = w
                .iter()
                .map(|&x| n as f64 * if total > 0.0 { f64::from(x / total) } else { 1.0 / w.len() as f64 })
                .collect();
            for (i, &x) in w.iter().enumerate() {
                if total > 0.0 && x == 0.0 {
                    assert_eq!(observed[i], 0.0, "case {c}: light {i} of weight 0 was drawn");
                }
            }
            fam.check(&format!("weights {w:?}"), chi2_test(&observed, &expected, 5.0).p_value);
        }
        fam.finish();
    }

    #[test]
    fn all_zero_is_uniform_and_ends_of_u_are_valid() {
        let sel = LightSelector::new(&[0.0, -1.0, 0.0]);
        for i in 0..3 {
            assert!((sel.pmf(i) - 1.0 / 3.0).abs() < 1e-7);
        }
        let sel = LightSelector::new(&[0.0, 1.0, 0.0, 3.0]);
        for u in [0.0, 0.25, 0.5, 1.0_f32.next_down(), 1.0] {
            let (i, p, v) = sel.sample(u);
            assert!(p > 0.0 && (i == 1 || i == 3), "u = {u}: light {i}");
            assert!((0.0..1.0).contains(&v), "u = {u}: remapped {v}");
        }
        let one = LightSelector::new(&[2.0]);
        assert_eq!(one.sample(0.375), (0, 1.0, 0.375));
        assert!(LightSelector::new(&[]).is_empty());
    }

    /// The remapped u is uniform on [0, 1), over all draws and given each light: KS, 100 000
    /// draws per set of weights.
    #[test]
    fn remapped_u_is_uniform() {
        let w = [3.0_f32, 0.0, 1.0, 0.5, 2.5];
        let sel = LightSelector::new(&w);
        let lit: Vec<usize> = (0..w.len()).filter(|&i| w[i] > 0.0).collect();
        let mut fam = TestFamily::new(ALPHA, 1 + lit.len());
        let mut all = Vec::new();
        let mut per_light = vec![Vec::new(); w.len()];
        let mut s = Sampler::new(300, 0, 0);
        for _ in 0..100_000 {
            let (i, _, v) = sel.sample(s.next_f32());
            all.push(f64::from(v));
            per_light[i].push(f64::from(v));
        }
        let uniform = |x: f64| x.clamp(0.0, 1.0);
        fam.check("all draws", ks_test(&mut all, uniform).p_value);
        for i in lit {
            fam.check(&format!("given light {i}"), ks_test(&mut per_light[i], uniform).p_value);
        }
        fam.finish();
    }

    #[test]
    #[should_panic(expected = "no lights")]
    fn sampling_an_empty_selector_panics() {
        LightSelector::new(&[]).sample(0.5);
    }
}
