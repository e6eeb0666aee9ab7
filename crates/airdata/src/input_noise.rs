//! Per-sample noise of the measured inputs (surfaces and rpm or thrust), shared by both
//! filter architectures: the tuning's values for live inputs, a wide one for a surface whose
//! reading has frozen.

use crate::{AirDataTuning, N_INPUTS};
use nalgebra::{SMatrix, SVector};

/// The inputs' per-sample noise variances, packed input order.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct InputNoise {
    /// Variances in use (raised for frozen surfaces).
    var: SVector<f64, N_INPUTS>,
    /// Variances of live inputs.
    nominal: SVector<f64, N_INPUTS>,
}

impl InputNoise {
    /// Surfaces at `surface_noise_std_rad`, the fourth input at `rpm_noise_std` (5.2).
    pub(crate) fn new(tuning: &AirDataTuning) -> Self {
        let s = tuning.surface_noise_std_rad.powi(2);
        let var = SVector::<f64, N_INPUTS>::new(s, s, s, tuning.rpm_noise_std.powi(2));
        Self { var, nominal: var }
    }

    /// The fourth input is a thrust: `thrust_noise_std_n` instead of the rpm noise.
    pub(crate) fn use_thrust(&mut self, tuning: &AirDataTuning) {
        self.var[3] = tuning.thrust_noise_std_n.powi(2);
        self.nominal[3] = self.var[3];
    }

    /// The fourth input's noise given directly (a jet's N1 or a throttle command, whose
    /// noise the identifier measured), in the input's unit.
    pub(crate) fn set_propulsion_std(&mut self, std: f64) {
        self.var[3] = std * std;
        self.nominal[3] = self.var[3];
    }

    /// Marks a surface (packed slot 0-2) as frozen or live: a frozen reading says nothing of
    /// where the surface is, so its noise becomes
    /// [`FROZEN_INPUT_STD_RAD`](crate::estimator::FROZEN_INPUT_STD_RAD).
    pub(crate) fn set_frozen(&mut self, slot: usize, frozen: bool) {
        if slot < 3 {
            self.var[slot] = if frozen {
                crate::estimator::FROZEN_INPUT_STD_RAD.powi(2)
            } else {
                self.nominal[slot]
            };
        }
    }

    /// The per-sample covariance, diagonal.
    pub(crate) fn covariance(&self) -> SMatrix<f64, N_INPUTS, N_INPUTS> {
        SMatrix::from_diagonal(&self.var)
    }
}
