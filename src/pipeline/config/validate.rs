//! The configuration's checks: every numeric key range-checked where it enters (with the key
//! named), and the cut-offs against the rates of the session they filter.

use super::*;

impl Config {
    pub(super) fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let bad = |what: String| Err(ConfigError::Invalid { path: origin.to_string(), what });
        // Upper bounds of every numeric key, checked first (finiteness and the lower bounds
        // follow, key by key): a value beyond them is a typo or a unit slip, and some (gains,
        // rates) would make a run take hours.
        let (k, t, g, e, fa, a) =
            (&self.kinematics, &self.kinetics, &self.grf_estimate, &self.emg, &self.fatigue, &self.activation);
        for (key, v, max) in [
            ("kinematics.cutoff_hz", k.cutoff_hz, MAX_FREQUENCY_HZ),
            ("kinematics.gap_fill_max_s", k.gap_fill_max_s, MAX_DURATION_S),
            ("kinematics.marker_radius_m", k.marker_radius_m, 0.1),
            ("kinetics.force_cutoff_hz", t.force_cutoff_hz, MAX_FREQUENCY_HZ),
            ("kinetics.plate_foot_max_distance_m", t.plate_foot_max_distance_m, 10.0),
            ("kinetics.max_plate_contact_s", t.max_plate_contact_s, MAX_DURATION_S),
            ("grf_estimate.foot_speed_threshold_m_s", g.foot_speed_threshold_m_s, 100.0),
            ("grf_estimate.plate_threshold_n", g.plate_threshold_n, 1e5),
            ("grf_estimate.cop_min_force_n", g.cop_min_force_n, 1e5),
            ("grf_estimate.plate_cutoff_hz", g.plate_cutoff_hz, MAX_FREQUENCY_HZ),
            ("grf_estimate.marker_cutoff_hz", g.marker_cutoff_hz, MAX_FREQUENCY_HZ),
            ("grf_estimate.floor_height_m", g.floor_height_m.abs(), 100.0),
            ("emg.band_low_hz", e.band_low_hz, MAX_FREQUENCY_HZ),
            ("emg.band_high_hz", e.band_high_hz, MAX_FREQUENCY_HZ),
            ("emg.cutoff_hz", e.cutoff_hz, MAX_FREQUENCY_HZ),
            ("emg.rate_hz", e.rate_hz, MAX_FREQUENCY_HZ),
            ("emg.max_median_frequency_hz", e.max_median_frequency_hz, MAX_FREQUENCY_HZ),
            ("fatigue.rest_between_s", fa.rest_between_s, MAX_DURATION_S),
            ("fatigue.development_gain_per_s", fa.development_gain_per_s, MAX_FATIGUE_GAIN_PER_S),
            ("fatigue.relaxation_gain_per_s", fa.relaxation_gain_per_s, MAX_FATIGUE_GAIN_PER_S),
            ("activation.max_velocity_factor", a.max_velocity_factor, 100.0),
            ("activation.velocity_cutoff_hz", a.velocity_cutoff_hz, MAX_FREQUENCY_HZ),
            ("activation.excitation_cutoff_hz", a.excitation_cutoff_hz, MAX_FREQUENCY_HZ),
            ("activation.activation_time_constant_s", a.activation_time_constant_s, 1.0),
            ("activation.deactivation_time_constant_s", a.deactivation_time_constant_s, 1.0),
            ("muscles.sigma_n_per_cm2", self.muscles.sigma_n_per_cm2, 1000.0),
        ] {
            if !v.is_finite() {
                return bad(format!("{key} must be a finite number, got {v}"));
            }
            if v > max {
                return bad(format!("{key} must be at most {max}, got {v}"));
            }
        }
        for (joint, r) in &fa.rates {
            for (key, v) in [("fatigue_per_s", r.fatigue_per_s), ("recovery_per_s", r.recovery_per_s)] {
                if v > MAX_FATIGUE_RATE_PER_S {
                    return bad(format!(
                        "fatigue.rates.{joint}.{key} must be at most {MAX_FATIGUE_RATE_PER_S}, got {v}"
                    ));
                }
            }
        }
        for (kind, m) in &t.segment_mass_kg {
            if *m > 300.0 {
                return bad(format!("kinetics.segment_mass_kg.{kind} must be at most 300 kg, got {m}"));
            }
        }
        for f in crate::session::SubjectField::ALL {
            if let Some(v) = self.subject.value(f)
                && let Some(why) = f.unusable(v)
            {
                return bad(format!("subject.{}: {why}", f.key()));
            }
        }
        for (name, v) in &self.subject.other {
            if !v.is_finite() {
                return bad(format!("subject.other.{name} must be a finite number, got {v}"));
            }
        }
        if !(k.cutoff_hz.is_finite() && k.cutoff_hz > 0.0) {
            return bad(format!("kinematics.cutoff_hz must be a positive frequency, got {}", k.cutoff_hz));
        }
        if !(k.gap_fill_max_s.is_finite() && k.gap_fill_max_s >= 0.0) {
            return bad(format!("kinematics.gap_fill_max_s must be ≥ 0, got {}", k.gap_fill_max_s));
        }
        if !(k.marker_radius_m.is_finite() && k.marker_radius_m >= 0.0) {
            return bad(format!("kinematics.marker_radius_m must be ≥ 0, got {}", k.marker_radius_m));
        }
        for (kind, m) in &t.segment_mass_kg {
            if crate::body::segments::SegmentKind::from_key(kind).is_none() {
                return bad(format!(
                    "kinetics.segment_mass_kg: unknown segment {kind:?}; use foot, shank, thigh, lower_trunk, upper_trunk, upper_arm, forearm, hand or head"
                ));
            }
            if !(m.is_finite() && *m > 0.0) {
                return bad(format!("kinetics.segment_mass_kg.{kind} must be a positive mass, got {m}"));
            }
        }
        if t.max_plate_contact_s <= 0.0 {
            return bad(format!(
                "kinetics.max_plate_contact_s must be a positive duration, got {}",
                t.max_plate_contact_s
            ));
        }
        if !(t.force_cutoff_hz.is_finite() && t.force_cutoff_hz >= 0.0) {
            return bad(format!("kinetics.force_cutoff_hz must be ≥ 0 (0: no filter), got {}", t.force_cutoff_hz));
        }
        for (key, v) in [
            ("foot_speed_threshold_m_s", g.foot_speed_threshold_m_s),
            ("plate_threshold_n", g.plate_threshold_n),
            ("cop_min_force_n", g.cop_min_force_n),
            ("marker_cutoff_hz", g.marker_cutoff_hz),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("grf_estimate.{key} must be positive, got {v}"));
            }
        }
        if !(g.plate_cutoff_hz.is_finite() && g.plate_cutoff_hz >= 0.0) {
            return bad(format!("grf_estimate.plate_cutoff_hz must be ≥ 0 (0: raw plates), got {}", g.plate_cutoff_hz));
        }
        if !g.floor_height_m.is_finite() {
            return bad(format!("grf_estimate.floor_height_m must be finite, got {}", g.floor_height_m));
        }
        for (key, v) in [
            ("band_low_hz", e.band_low_hz),
            ("band_high_hz", e.band_high_hz),
            ("cutoff_hz", e.cutoff_hz),
            ("rate_hz", e.rate_hz),
            ("max_median_frequency_hz", e.max_median_frequency_hz),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("emg.{key} must be a positive frequency, got {v}"));
            }
        }
        if e.band_low_hz >= e.band_high_hz {
            return bad(format!(
                "emg.band_low_hz ({}) must be below emg.band_high_hz ({})",
                e.band_low_hz, e.band_high_hz
            ));
        }
        for (key, v) in [
            ("mains_fraction", e.mains_fraction),
            ("low_frequency_fraction", e.low_frequency_fraction),
            ("white_noise_flatness", e.white_noise_flatness),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 1.0) {
                return bad(format!("emg.{key} must be in (0, 1], got {v}"));
            }
        }
        if fa.repetitions == 0 || fa.repetitions > MAX_FATIGUE_REPETITIONS {
            return bad(format!("fatigue.repetitions must be 1 to {MAX_FATIGUE_REPETITIONS}, got {}", fa.repetitions));
        }
        if !(fa.rest_between_s.is_finite() && fa.rest_between_s >= 0.0) {
            return bad(format!("fatigue.rest_between_s must be ≥ 0, got {}", fa.rest_between_s));
        }
        for (key, v) in
            [("development_gain_per_s", fa.development_gain_per_s), ("relaxation_gain_per_s", fa.relaxation_gain_per_s)]
        {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("fatigue.{key} must be positive, got {v}"));
            }
        }
        for (joint, r) in &fa.rates {
            if crate::fatigue::three_compartment::Joint::from_name(joint).is_none() {
                return bad(format!(
                    "fatigue.rates.{joint}: unknown joint; joints: ankle, knee, trunk, shoulder, elbow, hand, general"
                ));
            }
            for (key, v) in [("fatigue_per_s", r.fatigue_per_s), ("recovery_per_s", r.recovery_per_s)] {
                if !(v.is_finite() && v >= 0.0) {
                    return bad(format!("fatigue.rates.{joint}.{key} must be ≥ 0, got {v}"));
                }
            }
        }
        let mu = &self.muscles;
        if !(mu.sigma_n_per_cm2.is_finite() && mu.sigma_n_per_cm2 > 0.0) {
            return bad(format!("muscles.sigma_n_per_cm2 must be positive, got {}", mu.sigma_n_per_cm2));
        }
        if !matches!(mu.so_exponent, 2 | 3) {
            return bad(format!("muscles.so_exponent must be 2 or 3, got {}", mu.so_exponent));
        }
        if !(mu.singular_threshold.is_finite() && (0.0..1.0).contains(&mu.singular_threshold)) {
            return bad(format!("muscles.singular_threshold must be in [0, 1), got {}", mu.singular_threshold));
        }
        for (key, v) in [
            ("max_velocity_factor", a.max_velocity_factor),
            ("velocity_cutoff_hz", a.velocity_cutoff_hz),
            ("excitation_cutoff_hz", a.excitation_cutoff_hz),
            ("activation_time_constant_s", a.activation_time_constant_s),
            ("deactivation_time_constant_s", a.deactivation_time_constant_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("activation.{key} must be positive, got {v}"));
            }
        }
        if let Err(e) = crate::emg::ChannelMap::with_overrides(&a.emg_map) {
            return bad(format!("activation.emg_map: {e}"));
        }
        Ok(())
    }

    /// Checks the cut-offs against the rates of `session` for the stages this configuration
    /// runs: each must be below half the rate of the data it filters (the filters would refuse
    /// it, without naming the key).
    pub fn check_for_session(&self, session: &crate::session::Session) -> Result<(), ConfigError> {
        let runs = |s: &str| s.parse::<StageName>().is_ok_and(|s| self.runs(s));
        let bad = |what: String| Err(ConfigError::Invalid { path: "configuration".to_string(), what });
        let below = |key: &str, cutoff: f64, what: &str, rate: f64| -> Result<(), ConfigError> {
            if cutoff > 0.0 && rate > 0.0 && cutoff >= 0.5 * rate {
                return bad(format!(
                    "{key} = {cutoff} Hz is not below half the {what} rate ({rate} Hz, Nyquist {} Hz) of this session",
                    0.5 * rate
                ));
            }
            Ok(())
        };
        if runs("kinematics")
            && let Some(m) = session.markers()
        {
            below("kinematics.cutoff_hz", self.kinematics.cutoff_hz, "marker", m.time.rate.0)?;
            if runs("gait_events") || runs("grf_estimate") {
                below("grf_estimate.marker_cutoff_hz", self.grf_estimate.marker_cutoff_hz, "marker", m.time.rate.0)?;
            }
        }
        // Which analog channels are EMG is the stage's decision; a cut-off at or above half the
        // highest analog rate fails on every one of them.
        let analog_rate = session.analogs.iter().map(|a| a.time.rate.0).fold(0.0, f64::max);
        if (runs("emg") || runs("fatigue_emg")) && analog_rate > 0.0 {
            below("emg.cutoff_hz", self.emg.cutoff_hz, "highest analog", analog_rate)?;
        }
        let plate_rate = session.force_plates.iter().map(|p| p.time.rate.0).fold(f64::INFINITY, f64::min);
        if plate_rate.is_finite() {
            if runs("kinetics") {
                below("kinetics.force_cutoff_hz", self.kinetics.force_cutoff_hz, "force plate", plate_rate)?;
            }
            if runs("grf_estimate") {
                below("grf_estimate.plate_cutoff_hz", self.grf_estimate.plate_cutoff_hz, "force plate", plate_rate)?;
            }
        }
        Ok(())
    }
}
