//! Geodetic positions (latitude, longitude, height) to a local metric frame: east, north, up
//! on the plane tangent to the ellipsoid at a reference fix (the first one of a track).

/// An ellipsoid of revolution: semi-major axis and flattening.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid {
    /// Equatorial radius, m.
    pub a_m: f64,
    /// Flattening `(a − b) / a` (0: a sphere).
    pub flattening: f64,
}

impl Ellipsoid {
    /// WGS-84, the GPS ellipsoid.
    pub const WGS84: Self = Self { a_m: 6_378_137.0, flattening: 1.0 / 298.257_223_563 };

    /// First eccentricity squared, `f (2 − f)`.
    #[must_use]
    pub fn e2(&self) -> f64 {
        self.flattening * (2.0 - self.flattening)
    }

    /// Earth-centred, Earth-fixed coordinates (m) of latitude and longitude (degrees) and
    /// height above the ellipsoid (m).
    #[must_use]
    pub fn ecef(&self, lat_deg: f64, lon_deg: f64, height_m: f64) -> [f64; 3] {
        let (sin_lat, cos_lat) = lat_deg.to_radians().sin_cos();
        let (sin_lon, cos_lon) = lon_deg.to_radians().sin_cos();
        let e2 = self.e2();
        // Prime-vertical radius of curvature.
        let n = self.a_m / (1.0 - e2 * sin_lat * sin_lat).sqrt();
        [
            (n + height_m) * cos_lat * cos_lon,
            (n + height_m) * cos_lat * sin_lon,
            (n * (1.0 - e2) + height_m) * sin_lat,
        ]
    }

    /// East, north, up (m) of `point` on the plane tangent at `reference`, both
    /// `[latitude_deg, longitude_deg, height_m]`: the ECEF difference turned into the
    /// reference's local frame (exact, no small-offset approximation).
    #[must_use]
    pub fn enu(&self, reference: [f64; 3], point: [f64; 3]) -> [f64; 3] {
        let r = self.ecef(reference[0], reference[1], reference[2]);
        let p = self.ecef(point[0], point[1], point[2]);
        let d = [p[0] - r[0], p[1] - r[1], p[2] - r[2]];
        let (sin_lat, cos_lat) = reference[0].to_radians().sin_cos();
        let (sin_lon, cos_lon) = reference[1].to_radians().sin_cos();
        [
            -sin_lon * d[0] + cos_lon * d[1],
            -sin_lat * cos_lon * d[0] - sin_lat * sin_lon * d[1] + cos_lat * d[2],
            cos_lat * cos_lon * d[0] + cos_lat * sin_lon * d[1] + sin_lat * d[2],
        ]
    }
}

/// Whether an east/north pair looks like UTM (metres: easting in the zone's 100–900 km,
/// northing 0–10,000 km) rather than latitude and longitude in degrees.
#[must_use]
pub fn looks_like_utm(first: f64, second: f64) -> bool {
    (100_000.0..=900_000.0).contains(&first) && (0.0..=10_000_000.0).contains(&second)
}

/// Whether a pair looks like latitude and longitude in degrees.
#[must_use]
pub fn looks_like_degrees(lat: f64, lon: f64) -> bool {
    lat.abs() <= 90.0 && lon.abs() <= 180.0
}
