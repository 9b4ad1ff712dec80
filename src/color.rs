//! RGB colour: linear Rec. 709 primaries, as in Mitsuba 3's `rgb` variants.

/// Linear RGB radiance or reflectance.
pub type Rgb = glam::Vec3;

/// Rec. 709 luminance of linear RGB.
#[inline]
pub fn luminance(c: Rgb) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Planck's law: spectral radiance of a black body at `kelvin`, at wavelength `nm`, in
/// W·sr⁻¹·m⁻²·nm⁻¹.
pub fn planck(nm: f64, kelvin: f64) -> f64 {
    const H: f64 = 6.626_070_15e-34;
    const C: f64 = 2.997_924_58e8;
    const KB: f64 = 1.380_649e-23;
    let l = nm * 1e-9;
    let radiance_per_m = 2.0 * H * C * C / (l.powi(5) * ((H * C / (l * KB * kelvin)).exp_m1()));
    radiance_per_m * 1e-9
}

/// The CIE 1931 2° colour-matching functions x̄, ȳ, z̄ at `nm`, by the multi-lobe Gaussian fit of
/// Wyman, Sloan and Shirley 2013 (within the tabulated functions' own measurement error for
/// rendering, and no table to ship).
pub fn cie_xyz_bar(nm: f64) -> [f64; 3] {
    let g = |x: f64, mu: f64, s1: f64, s2: f64| {
        let t = (x - mu) / if x < mu { s1 } else { s2 };
        (-0.5 * t * t).exp()
    };
    let x = 1.056 * g(nm, 599.8, 37.9, 31.0) + 0.362 * g(nm, 442.0, 16.0, 26.7)
        - 0.065 * g(nm, 501.1, 20.4, 26.2);
    let y = 0.821 * g(nm, 568.8, 46.9, 40.5) + 0.286 * g(nm, 530.9, 16.3, 31.1);
    let z = 1.217 * g(nm, 437.0, 11.8, 36.0) + 0.681 * g(nm, 459.0, 26.0, 13.8);
    [x, y, z]
}

/// Linear Rec. 709 RGB of CIE XYZ (D65 white).
pub fn xyz_to_rgb([x, y, z]: [f64; 3]) -> Rgb {
    Rgb::new(
        (3.240_454_2 * x - 1.537_138_5 * y - 0.498_531_4 * z) as f32,
        (-0.969_266_0 * x + 1.876_010_8 * y + 0.041_556_0 * z) as f32,
        (0.055_643_4 * x - 0.204_025_9 * y + 1.057_225_2 * z) as f32,
    )
}

/// The colour of a black body at `kelvin`, normalised as pbrt-v4 normalises its blackbody
/// spectrum: Planck's law divided by its own peak (Wien's λ_max = 2.8977721e6 nm·K / T), so its
/// brightest wavelength has value 1, projected to XYZ by ∫ S x̄ dλ / ∫ ȳ dλ over 360–830 nm, then to
/// linear Rec. 709 RGB (negative components of saturated colours clamped to 0). A 6500 K body
/// is nearly white at about 0.8; 1000 K is a dim deep red. 0 K (or below) is black.
pub fn blackbody_rgb(kelvin: f32) -> Rgb {
    if kelvin.is_nan() || kelvin <= 0.0 {
        return Rgb::ZERO;
    }
    let t = kelvin as f64;
    let peak = planck(2.897_772_1e6 / t, t);
    let (mut xyz, mut y_integral) = ([0.0f64; 3], 0.0);
    let mut nm = 360.0;
    while nm <= 830.0 {
        let s = planck(nm, t) / peak;
        let bar = cie_xyz_bar(nm);
        for k in 0..3 {
            xyz[k] += s * bar[k];
        }
        y_integral += bar[1];
        nm += 1.0;
    }
    xyz_to_rgb(xyz.map(|v| v / y_integral)).max(Rgb::ZERO)
}

/// [`blackbody_rgb`] tabulated every 10 K up to 40,000 K and interpolated linearly: what a
/// temperature grid is mapped through per lookup (the integral costs microseconds; the table,
/// nanoseconds).
#[derive(Clone, Debug)]
pub struct BlackbodyTable {
    rgb: Vec<Rgb>,
}

impl BlackbodyTable {
    /// Kelvin between entries.
    const STEP: f32 = 10.0;
    /// The hottest tabulated temperature; hotter is clamped to it.
    pub const MAX_KELVIN: f32 = 40_000.0;

    /// The table.
    pub fn new() -> Self {
        let n = (Self::MAX_KELVIN / Self::STEP) as usize + 1;
        Self { rgb: (0..n).map(|i| blackbody_rgb(i as f32 * Self::STEP)).collect() }
    }

    /// The colour at `kelvin` (≤ 0: black).
    #[inline]
    pub fn at(&self, kelvin: f32) -> Rgb {
        if kelvin.is_nan() || kelvin <= 0.0 {
            return Rgb::ZERO;
        }
        let x = (kelvin / Self::STEP).min((self.rgb.len() - 1) as f32);
        let i = (x as usize).min(self.rgb.len() - 2);
        let w = x - i as f32;
        self.rgb[i] * (1.0 - w) + self.rgb[i + 1] * w
    }
}

impl Default for BlackbodyTable {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_energy_white_is_white_and_blackbodies_redden_as_they_cool() {
        // A flat spectrum (illuminant E) has Y = 1 and is slightly pink against D65 white:
        // linear Rec. 709 (1.2049, 0.9484, 0.9086) from the tabulated functions.
        let (mut xyz, mut yi) = ([0.0f64; 3], 0.0);
        for nm in 360..=830 {
            let b = cie_xyz_bar(nm as f64);
            for k in 0..3 {
                xyz[k] += b[k];
            }
            yi += b[1];
        }
        let white = xyz_to_rgb(xyz.map(|v| v / yi));
        assert!((white - Rgb::new(1.2049, 0.9484, 0.9086)).abs().max_element() < 0.01, "{white}");
        let (warm, hot) = (blackbody_rgb(1500.0), blackbody_rgb(6500.0));
        assert!(warm.x > 5.0 * warm.z && warm.x > warm.y, "1500 K is red: {warm}");
        assert!((hot.x / hot.z - 1.0).abs() < 0.2, "6500 K is about white: {hot}");
        assert_eq!(blackbody_rgb(0.0), Rgb::ZERO);
        // Planck's peak by Wien's law: the normalised spectrum is 1 there, below 1 either side.
        let t = 3000.0;
        let peak = 2.897_772_1e6 / t;
        let p = planck(peak, t);
        assert!(planck(peak - 20.0, t) < p && planck(peak + 20.0, t) < p);
        // The table interpolates the integral closely.
        let table = BlackbodyTable::new();
        for k in [800.0f32, 1234.5, 3333.3, 9876.0] {
            assert!(
                (table.at(k) - blackbody_rgb(k)).abs().max_element()
                    < 2e-3 * blackbody_rgb(k).max_element().max(1e-3)
            );
        }
    }
}
