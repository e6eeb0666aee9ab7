//! Geodetic position to a local flat-earth NED frame.

use crate::constants::{WGS84_A_M, WGS84_E2};
use nalgebra::Vector3;

/// Origin of a local NED frame on the WGS-84 ellipsoid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeodeticOrigin {
    /// Latitude [deg].
    pub lat_deg: f64,
    /// Longitude [deg].
    pub lon_deg: f64,
    /// Height above the ellipsoid [m].
    pub alt_m: f64,
}

impl GeodeticOrigin {
    /// Meridian and prime-vertical radii of curvature (R_N, R_E) [m] at the origin latitude.
    pub fn radii_m(&self) -> (f64, f64) {
        let s = self.lat_deg.to_radians().sin();
        let w = (1.0 - WGS84_E2 * s * s).sqrt();
        let r_prime_vertical = WGS84_A_M / w;
        let r_meridian = WGS84_A_M * (1.0 - WGS84_E2) / (w * w * w);
        (r_meridian, r_prime_vertical)
    }

    /// Geodetic position of a local NED offset [m] (inverse of [`ned_from_geodetic`]).
    pub fn geodetic_from_ned(&self, pos_ned_m: &Vector3<f64>) -> (f64, f64, f64) {
        let (r_n, r_e) = self.radii_m();
        let h = self.alt_m;
        let lat_deg = self.lat_deg + (pos_ned_m.x / (r_n + h)).to_degrees();
        let lon_deg = self.lon_deg
            + (pos_ned_m.y / ((r_e + h) * self.lat_deg.to_radians().cos())).to_degrees();
        (lat_deg, lon_deg, self.alt_m - pos_ned_m.z)
    }
}

/// Local NED position [m] of a geodetic point relative to `origin`, linearised about the origin
/// (flat earth, valid to centimetres within a few kilometres).
///
/// $$ n = (R_N + h_0)\,\Delta\lambda_{lat},\quad e = (R_E + h_0)\cos(lat_0)\,\Delta lon,\quad d = h_0 - h $$
pub fn ned_from_geodetic(
    origin: &GeodeticOrigin,
    lat_deg: f64,
    lon_deg: f64,
    alt_m: f64,
) -> Vector3<f64> {
    let (r_n, r_e) = origin.radii_m();
    let h = origin.alt_m;
    Vector3::new(
        (lat_deg - origin.lat_deg).to_radians() * (r_n + h),
        (lon_deg - origin.lon_deg).to_radians() * (r_e + h) * origin.lat_deg.to_radians().cos(),
        origin.alt_m - alt_m,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn ned_round_trip_and_degree_length() {
        let origin = GeodeticOrigin {
            lat_deg: 44.7258,
            lon_deg: -93.0759,
            alt_m: 400.0,
        };
        let pos = Vector3::new(1234.5, -678.9, -50.0);
        let (lat, lon, alt) = origin.geodetic_from_ned(&pos);
        let back = ned_from_geodetic(&origin, lat, lon, alt);
        assert_abs_diff_eq!((back - pos).norm(), 0.0, epsilon = 1e-6);
        // One degree of latitude at 45 N is about 111.1 km.
        let one_deg = ned_from_geodetic(&origin, origin.lat_deg + 1.0, origin.lon_deg, 400.0);
        assert_abs_diff_eq!(one_deg.x, 111_132.0, epsilon = 150.0);
    }
}
