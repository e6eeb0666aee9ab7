//! International Standard Atmosphere, troposphere (0 to 11 km).

use crate::constants::{G0_MPS2, LAPSE_KPM, P0_PA, R_AIR_JPKGK, T0_K};

/// ISA state at one geopotential height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Atmosphere {
    /// Static temperature T [K].
    pub temperature_k: f64,
    /// Static pressure p [Pa].
    pub pressure_pa: f64,
    /// Density rho [kg/m^3].
    pub density_kgpm3: f64,
}

impl Atmosphere {
    /// ISA troposphere at height `h_m` above mean sea level.
    ///
    /// $$ T = T_0 - \lambda h,\quad p = p_0 (T/T_0)^{g_0/(R\lambda)},\quad \rho = p/(R T) $$
    ///
    /// Heights above 11 km are clamped to the tropopause: the aircraft this tool is for do not
    /// fly there, and the simulator reports its height so a user can see it.
    ///
    /// # References
    /// ISO 2533:1975; Stevens & Lewis, *Aircraft Control and Simulation*, 3rd ed., §1.7.
    pub fn isa(h_m: f64) -> Self {
        let h = h_m.clamp(-1000.0, 11_000.0);
        let temperature_k = T0_K - LAPSE_KPM * h;
        let exponent = G0_MPS2 / (R_AIR_JPKGK * LAPSE_KPM);
        let pressure_pa = P0_PA * (temperature_k / T0_K).powf(exponent);
        let density_kgpm3 = pressure_pa / (R_AIR_JPKGK * temperature_k);
        Self {
            temperature_k,
            pressure_pa,
            density_kgpm3,
        }
    }

    /// Dynamic pressure qbar = rho V^2 / 2 [Pa] at true airspeed `v_mps` [thesis (3.13)].
    pub fn qbar_pa(&self, v_mps: f64) -> f64 {
        0.5 * self.density_kgpm3 * v_mps * v_mps
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// ISA table values are given to 4-5 significant figures.
    const TABLE_REL_TOL: f64 = 2e-4;

    #[test]
    fn sea_level_matches_isa_table() {
        let a = Atmosphere::isa(0.0);
        assert_relative_eq!(a.density_kgpm3, 1.225, max_relative = TABLE_REL_TOL);
        assert_relative_eq!(a.temperature_k, 288.15, max_relative = TABLE_REL_TOL);
    }

    #[test]
    fn two_km_matches_isa_table() {
        // ISA table: 2000 m: T = 275.15 K, p = 79 495 Pa, rho = 1.0065 kg/m^3.
        let a = Atmosphere::isa(2000.0);
        assert_relative_eq!(a.temperature_k, 275.15, max_relative = TABLE_REL_TOL);
        assert_relative_eq!(a.pressure_pa, 79_495.0, max_relative = TABLE_REL_TOL);
        assert_relative_eq!(a.density_kgpm3, 1.0065, max_relative = TABLE_REL_TOL);
    }
}
