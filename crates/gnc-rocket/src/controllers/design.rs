//! Which constants a design uses: the ones measured from the rapier bodies now, or the thesis's.

use crate::controllers::ControlInput;
use crate::model::DesignModel;
use serde::{Deserialize, Serialize};

/// The constants a controller is designed (and linearised) with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DesignConstants {
    /// m, J, l₁, l₂ read from the world at each use (fuel burns, legs and nozzle move): the
    /// vehicle as it is (default).
    #[default]
    Measured,
    /// The thesis's: m = 25.222 kg, J = 482.3 kg·m² (about the base, as the thesis used it),
    /// l₁ + l_n = 3.8677 + 0.1892 m as the gimbal's lever (the thesis's torque F_E φ (l₁ + l_n)),
    /// l₂ = 3.7 m — so gains designed on them are evaluated as the thesis designed them.
    Thesis,
}

impl DesignConstants {
    /// The thesis's constants as a [`DesignModel`] (g = 9.81 m/s²).
    pub fn thesis_model() -> DesignModel {
        DesignModel {
            mass_kg: 25.222,
            inertia_kgm2: 482.3,
            l1_m: 3.8677 + 0.1892,
            l2_m: 3.7,
            ln_m: 0.1892,
            gravity_m_s2: 9.81,
        }
    }

    /// The design model for this step.
    pub fn model(self, input: &ControlInput) -> DesignModel {
        match self {
            Self::Measured => input.measured_model(),
            Self::Thesis => Self::thesis_model(),
        }
    }

    /// From `measured` or `thesis`.
    ///
    /// # Errors
    /// Any other name.
    pub fn parse(s: &str) -> Result<Self, gnc::config::InvalidField> {
        match s {
            "measured" => Ok(Self::Measured),
            "thesis" => Ok(Self::Thesis),
            _ => Err(gnc::config::InvalidField::new("constants", s, "measured or thesis")),
        }
    }
}
