//! Multiple-testing control for suites of statistical tests.

/// Per-test significance level that keeps the family-wise error rate at
/// `family_alpha` across `tests` independent tests (Šidák correction):
/// 1 − (1 − α)^{1/m}.
///
/// Without it, a suite of 100 tests at α = 0.01 would fail spuriously about
/// 63% of the time. Evaluated as −expm1(ln1p(−α)/m) so that tiny α and large
/// m keep full precision.
///
/// # Panics
/// If `family_alpha` is not in (0, 1) or `tests` is 0.
pub fn sidak_alpha(family_alpha: f64, tests: usize) -> f64 {
    assert!(
        family_alpha > 0.0 && family_alpha < 1.0,
        "sidak_alpha: family alpha must be in (0, 1), got {family_alpha}"
    );
    assert!(tests > 0, "sidak_alpha: need at least one test");
    -((-family_alpha).ln_1p() / tests as f64).exp_m1()
}

/// A group of hypothesis tests sharing one family-wise significance level.
///
/// Every [`check`](Self::check) prints its p-value (so near-misses are
/// visible in test logs) and records failures instead of panicking at once,
/// so a single run reports *all* failing tests. [`finish`](Self::finish) then
/// panics if anything failed.
///
/// Dropping a family without calling `finish` panics too: otherwise a
/// forgotten `finish()` would make every test silently pass.
#[derive(Debug)]
pub struct TestFamily {
    planned: usize,
    alpha_per_test: f64,
    checked: usize,
    failures: Vec<String>,
    finished: bool,
}

impl TestFamily {
    /// A family of `tests` tests with family-wise error rate `family_alpha`.
    ///
    /// # Panics
    /// Under the same conditions as [`sidak_alpha`].
    pub fn new(family_alpha: f64, tests: usize) -> Self {
        Self {
            planned: tests,
            alpha_per_test: sidak_alpha(family_alpha, tests),
            checked: 0,
            failures: Vec::new(),
            finished: false,
        }
    }

    /// Significance level applied to each individual test.
    pub fn alpha_per_test(&self) -> f64 {
        self.alpha_per_test
    }

    /// Records the outcome of test `name` and returns whether it passed.
    ///
    /// A p-value that is NaN or outside [0, 1] counts as a failure: it means
    /// the test itself is broken (e.g. a χ² test with no degrees of freedom).
    pub fn check(&mut self, name: &str, p_value: f64) -> bool {
        self.checked += 1;
        eprintln!("{name}: p = {p_value:.6e} (alpha_per_test = {:.3e})", self.alpha_per_test);
        let failure = if !(0.0..=1.0).contains(&p_value) {
            Some(format!("{name}: invalid p-value {p_value}"))
        } else if p_value < self.alpha_per_test {
            Some(format!("{name}: p = {p_value:.6e} < {:.3e}", self.alpha_per_test))
        } else {
            None
        };
        let passed = failure.is_none();
        self.failures.extend(failure);
        passed
    }

    /// Ends the family.
    ///
    /// # Panics
    /// Listing every failed test, if any failed; or if the number of tests
    /// checked differs from the number planned. More than planned makes the
    /// correction too lax; fewer means some planned tests never ran (a loop
    /// skipped cases, or the count is stale), and a family that silently
    /// tests less than it claims is no evidence for what it skipped.
    pub fn finish(mut self) {
        self.finished = true;
        let mut failures = std::mem::take(&mut self.failures);
        if self.checked > self.planned {
            failures.push(format!(
                "family planned {} tests but checked {}; the Šidák correction is invalid",
                self.planned, self.checked
            ));
        } else if self.checked < self.planned {
            failures.push(format!(
                "family planned {} tests but checked only {}; {} planned tests never ran",
                self.planned,
                self.checked,
                self.planned - self.checked
            ));
        }
        assert!(
            failures.is_empty(),
            "{} of {} statistical tests failed:\n  {}",
            failures.len(),
            self.checked,
            failures.join("\n  ")
        );
    }
}

impl Drop for TestFamily {
    fn drop(&mut self) {
        if !self.finished && !std::thread::panicking() {
            panic!("TestFamily dropped without calling finish(); results would be ignored");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sidak_formula() {
        assert!((sidak_alpha(0.05, 1) - 0.05).abs() < 1e-15);
        let a = sidak_alpha(0.01, 10);
        assert!((a - (1.0 - 0.99_f64.powf(0.1))).abs() < 1e-15);
        // m tests at the corrected level reproduce the family-wise level.
        let m = 37;
        let family = 1.0 - (1.0 - sidak_alpha(0.01, m)).powi(m as i32);
        assert!((family - 0.01).abs() < 1e-14);
        // Tiny alpha keeps relative precision (≈ α/m).
        let tiny = sidak_alpha(1e-12, 1000);
        assert!((tiny / 1e-15 - 1.0).abs() < 1e-9, "{tiny}");
    }

    #[test]
    fn passing_family_finishes() {
        let mut fam = TestFamily::new(0.01, 3);
        assert!(fam.check("a", 0.5));
        assert!(fam.check("b", 1.0));
        assert!(fam.check("c", fam.alpha_per_test()));
        fam.finish();
    }

    #[test]
    #[should_panic(expected = "2 of 3 statistical tests failed")]
    fn failures_are_all_reported() {
        let mut fam = TestFamily::new(0.01, 3);
        assert!(!fam.check("low", 1e-9));
        assert!(fam.check("ok", 0.3));
        assert!(!fam.check("nan", f64::NAN));
        fam.finish();
    }

    #[test]
    #[should_panic(expected = "planned 1 tests but checked 2")]
    fn too_many_checks_fail() {
        let mut fam = TestFamily::new(0.01, 1);
        fam.check("a", 0.5);
        fam.check("b", 0.5);
        fam.finish();
    }

    #[test]
    #[should_panic(expected = "planned 12 tests but checked only 9; 3 planned tests never ran")]
    fn too_few_checks_fail() {
        let mut fam = TestFamily::new(0.01, 12);
        for i in 0..9 {
            assert!(fam.check(&format!("case {i}"), 0.5));
        }
        fam.finish();
    }

    #[test]
    #[should_panic(expected = "without calling finish")]
    fn forgetting_finish_panics() {
        let mut fam = TestFamily::new(0.01, 1);
        fam.check("a", 1e-9);
    }
}
