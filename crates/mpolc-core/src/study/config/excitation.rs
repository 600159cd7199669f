//! `[excitation]`: random ground motion (the Kanai–Tajimi filter, optionally with a
//! Clough–Penzien second filter), used by `mpolc rms`.

use std::path::Path;

use serde::Deserialize;

use crate::ground::excitation::{CloughPenzien, KanaiTajimi};
use crate::study::config::error::ConfigError;

/// `clough-penzien = { omega-f = 1.5, zeta-f = 0.6 }`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct CloughPenzienConfig {
    /// ω_f (rad/s).
    pub omega_f: f64,
    /// ζ_f.
    pub zeta_f: f64,
}

/// `[excitation.kanai-tajimi]`: the Kanai–Tajimi ground filter ([`crate::ground::excitation`]).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct KanaiTajimiConfig {
    /// ω_g (rad/s).
    pub omega_g: f64,
    /// ζ_g in (0, 1].
    pub zeta_g: f64,
    /// Stationary RMS ground acceleration (m/s²); or `s0`.
    pub rms: Option<f64>,
    /// Two-sided PSD of the driving white noise (m²/s³); or `rms`.
    pub s0: Option<f64>,
    /// Optional Clough–Penzien second filter.
    pub clough_penzien: Option<CloughPenzienConfig>,
}

/// `[excitation]`: random ground motion, used by `mpolc rms`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct ExcitationConfig {
    /// `[excitation.kanai-tajimi]`.
    pub kanai_tajimi: KanaiTajimiConfig,
}

impl ExcitationConfig {
    /// The validated ground filter.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] at `excitation.kanai-tajimi.…` for what
    /// [`KanaiTajimi::new`] refuses.
    pub(crate) fn kanai_tajimi(&self, path: &Path) -> Result<KanaiTajimi, ConfigError> {
        let k = &self.kanai_tajimi;
        let cp = k.clough_penzien.map(|c| CloughPenzien { omega_f: c.omega_f, zeta_f: c.zeta_f });
        KanaiTajimi::new(k.omega_g, k.zeta_g, k.rms, k.s0, cp)
            .map_err(|e| ConfigError::invalid(path, &format!("excitation.kanai-tajimi.{}", e.key()), e.message()))
    }
}
