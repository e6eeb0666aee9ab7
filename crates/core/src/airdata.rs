//! Air-relative velocity in body axes and the air-data angles.

use nalgebra::Vector3;

/// True airspeed, angle of attack and sideslip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AirData {
    /// True airspeed V [m/s].
    pub airspeed_mps: f64,
    /// Angle of attack alpha [rad].
    pub alpha_rad: f64,
    /// Sideslip beta [rad].
    pub beta_rad: f64,
}

/// Below this airspeed [m/s] alpha and beta are undefined; they are reported as zero.
const V_EPS_MPS: f64 = 1e-6;

impl AirData {
    /// V, alpha, beta from the air-relative velocity `[u v w]` in body axes [thesis (3.2)].
    ///
    /// $$ V = \|[u\ v\ w]\|,\quad \alpha = \operatorname{atan2}(w, u),\quad \beta = \arcsin(v/V) $$
    pub fn from_uvw(v_air_body_mps: &Vector3<f64>) -> Self {
        let airspeed_mps = v_air_body_mps.norm();
        if airspeed_mps < V_EPS_MPS {
            return Self {
                airspeed_mps,
                alpha_rad: 0.0,
                beta_rad: 0.0,
            };
        }
        Self {
            airspeed_mps,
            alpha_rad: v_air_body_mps.z.atan2(v_air_body_mps.x),
            beta_rad: (v_air_body_mps.y / airspeed_mps).clamp(-1.0, 1.0).asin(),
        }
    }

    /// The body-axis air velocity `[u v w]` [m/s]:
    /// `u = V cos(alpha) cos(beta)`, `v = V sin(beta)`, `w = V sin(alpha) cos(beta)`.
    pub fn uvw(&self) -> Vector3<f64> {
        let (sa, ca) = self.alpha_rad.sin_cos();
        let (sb, cb) = self.beta_rad.sin_cos();
        Vector3::new(
            self.airspeed_mps * ca * cb,
            self.airspeed_mps * sb,
            self.airspeed_mps * sa * cb,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn round_trip(v in 1.0f64..100.0, a in -1.0f64..1.0, b in -1.0f64..1.0) {
            let air = AirData { airspeed_mps: v, alpha_rad: a, beta_rad: b };
            let back = AirData::from_uvw(&air.uvw());
            prop_assert!((back.airspeed_mps - v).abs() < 1e-10 * v);
            prop_assert!((back.alpha_rad - a).abs() < 1e-10);
            prop_assert!((back.beta_rad - b).abs() < 1e-10);
        }
    }
}
