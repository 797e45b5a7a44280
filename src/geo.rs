//! WGS84 geodesy: geodetic ↔ ECEF ↔ local ENU at the grid origin (SPEC §1, §7).
//!
//! Pure numeric code on the WGS84 ellipsoid (a = 6378137 m, f = 1/298.257223563); no flat-earth
//! shortcut anywhere. Angles in the public API are degrees, lengths metres.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// A reference ellipsoid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid {
    /// Semi-major axis, metres.
    pub a: f64,
    /// Flattening.
    pub f: f64,
}

impl Ellipsoid {
    /// The WGS84 ellipsoid.
    pub const WGS84: Ellipsoid = Ellipsoid {
        a: 6_378_137.0,
        f: 1.0 / 298.257_223_563,
    };

    /// First eccentricity squared.
    pub fn e2(&self) -> f64 {
        self.f * (2.0 - self.f)
    }
}

/// A WGS84 geodetic position: latitude/longitude in degrees, altitude in metres above the
/// ellipsoid (treated as AMSL throughout riskroute; the geoid is not modelled).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LatLonAlt {
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Altitude, metres.
    pub alt_m: f64,
}

/// A local East-North-Up position in metres relative to a [`GeoFrame`] origin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Enu {
    /// Metres east.
    pub east_m: f64,
    /// Metres north.
    pub north_m: f64,
    /// Metres up.
    pub up_m: f64,
}

/// A lon/lat box, degrees WGS84.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatLonBox {
    /// Southern edge, degrees north.
    pub south_deg: f64,
    /// Western edge, degrees east.
    pub west_deg: f64,
    /// Northern edge, degrees north.
    pub north_deg: f64,
    /// Eastern edge, degrees east.
    pub east_deg: f64,
}

impl LatLonBox {
    /// The empty box ([`LatLonBox::add`] grows it; not valid until it holds an area).
    pub const EMPTY: LatLonBox = LatLonBox {
        south_deg: f64::INFINITY,
        west_deg: f64::INFINITY,
        north_deg: f64::NEG_INFINITY,
        east_deg: f64::NEG_INFINITY,
    };

    /// Grow the box to hold (lat, lon); non-finite coordinates are ignored.
    pub fn add(&mut self, lat_deg: f64, lon_deg: f64) {
        if !(lat_deg.is_finite() && lon_deg.is_finite()) {
            return;
        }
        self.south_deg = self.south_deg.min(lat_deg);
        self.north_deg = self.north_deg.max(lat_deg);
        self.west_deg = self.west_deg.min(lon_deg);
        self.east_deg = self.east_deg.max(lon_deg);
    }

    /// True when the box has a positive, finite extent inside [-90, 90] × [-180, 180].
    pub fn is_valid(&self) -> bool {
        let all = [self.south_deg, self.west_deg, self.north_deg, self.east_deg];
        all.iter().all(|v| v.is_finite())
            && self.south_deg >= -90.0
            && self.north_deg <= 90.0
            && self.west_deg >= -180.0
            && self.east_deg <= 180.0
            && self.south_deg < self.north_deg
            && self.west_deg < self.east_deg
    }

    /// True when (lat, lon) lies inside the box or on its edge.
    pub fn contains(&self, lat_deg: f64, lon_deg: f64) -> bool {
        (self.south_deg..=self.north_deg).contains(&lat_deg)
            && (self.west_deg..=self.east_deg).contains(&lon_deg)
    }
}

impl std::fmt::Display for LatLonBox {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "lat {:.5}–{:.5}, lon {:.5}–{:.5}",
            self.south_deg, self.north_deg, self.west_deg, self.east_deg
        )
    }
}

/// Geodetic → ECEF (metres).
pub fn geodetic_to_ecef(p: LatLonAlt, ell: Ellipsoid) -> Vector3<f64> {
    let lat = p.lat_deg.to_radians();
    let lon = p.lon_deg.to_radians();
    let (sl, cl) = lat.sin_cos();
    let n = ell.a / (1.0 - ell.e2() * sl * sl).sqrt();
    Vector3::new(
        (n + p.alt_m) * cl * lon.cos(),
        (n + p.alt_m) * cl * lon.sin(),
        (n * (1.0 - ell.e2()) + p.alt_m) * sl,
    )
}

/// ECEF → geodetic, by Bowring's initial value and Newton iterations on latitude (sub-micrometre
/// for altitudes between -10 km and 100 km).
pub fn ecef_to_geodetic(x: Vector3<f64>, ell: Ellipsoid) -> LatLonAlt {
    let e2 = ell.e2();
    let b = ell.a * (1.0 - ell.f);
    let ep2 = (ell.a * ell.a - b * b) / (b * b);
    let p = (x.x * x.x + x.y * x.y).sqrt();
    let lon = x.y.atan2(x.x);
    // Bowring's formula as the starting point.
    let theta = (x.z * ell.a).atan2(p * b);
    let (st, ct) = theta.sin_cos();
    let mut lat = (x.z + ep2 * b * st.powi(3)).atan2(p - e2 * ell.a * ct.powi(3));
    let mut alt = 0.0;
    for _ in 0..5 {
        let sl = lat.sin();
        let n = ell.a / (1.0 - e2 * sl * sl).sqrt();
        alt = if lat.cos().abs() > 1e-10 {
            p / lat.cos() - n
        } else {
            x.z.abs() / sl.abs() - n * (1.0 - e2)
        };
        let next = x.z.atan2(p * (1.0 - e2 * n / (n + alt)));
        if (next - lat).abs() < 1e-15 {
            lat = next;
            break;
        }
        lat = next;
    }
    let sl = lat.sin();
    let n = ell.a / (1.0 - e2 * sl * sl).sqrt();
    if lat.cos().abs() > 1e-10 {
        alt = p / lat.cos() - n;
    }
    LatLonAlt {
        lat_deg: lat.to_degrees(),
        lon_deg: lon.to_degrees(),
        alt_m: alt,
    }
}

/// A local tangent-plane frame (ENU) anchored at a geodetic origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeoFrame {
    origin: LatLonAlt,
    origin_ecef: Vector3<f64>,
    /// Rows: east, north, up unit vectors in ECEF.
    rot: Matrix3<f64>,
    ell: Ellipsoid,
}

impl GeoFrame {
    /// A frame at `origin` on WGS84.
    pub fn new(origin: LatLonAlt) -> Self {
        let ell = Ellipsoid::WGS84;
        let lat = origin.lat_deg.to_radians();
        let lon = origin.lon_deg.to_radians();
        let (sl, cl) = lat.sin_cos();
        let (so, co) = lon.sin_cos();
        #[rustfmt::skip]
        let rot = Matrix3::new(
            -so,       co,      0.0,
            -sl * co, -sl * so, cl,
            cl * co,   cl * so, sl,
        );
        GeoFrame {
            origin,
            origin_ecef: geodetic_to_ecef(origin, ell),
            rot,
            ell,
        }
    }

    /// The frame's origin.
    pub fn origin(&self) -> LatLonAlt {
        self.origin
    }

    /// Geodetic → local ENU.
    pub fn to_enu(&self, p: LatLonAlt) -> Enu {
        let d = self.rot * (geodetic_to_ecef(p, self.ell) - self.origin_ecef);
        Enu {
            east_m: d.x,
            north_m: d.y,
            up_m: d.z,
        }
    }

    /// Local ENU → geodetic.
    pub fn to_geodetic(&self, e: Enu) -> LatLonAlt {
        let x = self.origin_ecef + self.rot.transpose() * Vector3::new(e.east_m, e.north_m, e.up_m);
        ecef_to_geodetic(x, self.ell)
    }

    /// Local east/north (metres) of a lon/lat feature point, as SPEC §1 defines it: the point at
    /// the origin's ground altitude, through ECEF → ENU, up component dropped.
    pub fn lonlat_to_local(&self, lon_deg: f64, lat_deg: f64) -> (f64, f64) {
        let e = self.to_enu(LatLonAlt {
            lat_deg,
            lon_deg,
            alt_m: self.origin.alt_m,
        });
        (e.east_m, e.north_m)
    }

    /// Inverse of [`GeoFrame::lonlat_to_local`]: the lon/lat of local east/north, on the origin's
    /// altitude surface (solved iteratively so that round trips are exact to well under 1 mm).
    pub fn local_to_lonlat(&self, east_m: f64, north_m: f64) -> (f64, f64) {
        // Find up such that the geodetic altitude of (east, north, up) equals the origin altitude.
        let mut up = 0.0;
        let mut g = self.to_geodetic(Enu {
            east_m,
            north_m,
            up_m: up,
        });
        for _ in 0..6 {
            let dz = g.alt_m - self.origin.alt_m;
            if dz.abs() < 1e-9 {
                break;
            }
            up -= dz;
            g = self.to_geodetic(Enu {
                east_m,
                north_m,
                up_m: up,
            });
        }
        (g.lon_deg, g.lat_deg)
    }

    /// Geodetic position of a point given by local east/north and a height above the origin's
    /// altitude surface (so `height_m` is exactly `alt_m − origin.alt_m` of the result).
    pub fn local_to_geodetic(&self, east_m: f64, north_m: f64, height_m: f64) -> LatLonAlt {
        let (lon, lat) = self.local_to_lonlat(east_m, north_m);
        LatLonAlt {
            lat_deg: lat,
            lon_deg: lon,
            alt_m: self.origin.alt_m + height_m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_needs_an_area() {
        let mut b = LatLonBox::EMPTY;
        assert!(!b.is_valid());
        b.add(1.0, 2.0);
        assert!(!b.is_valid(), "one point has no area");
        b.add(f64::NAN, 3.0);
        b.add(1.5, 2.5);
        let want = LatLonBox {
            south_deg: 1.0,
            west_deg: 2.0,
            north_deg: 1.5,
            east_deg: 2.5,
        };
        assert_eq!(b, want);
        assert!(b.is_valid() && b.contains(1.0, 2.5) && !b.contains(1.6, 2.2));
        assert_eq!(b.to_string(), "lat 1.00000–1.50000, lon 2.00000–2.50000");
    }

    #[test]
    fn ecef_reference() {
        // Equator / prime meridian.
        let x = geodetic_to_ecef(
            LatLonAlt {
                lat_deg: 0.0,
                lon_deg: 0.0,
                alt_m: 0.0,
            },
            Ellipsoid::WGS84,
        );
        assert!((x.x - 6_378_137.0).abs() < 1e-6 && x.y.abs() < 1e-6 && x.z.abs() < 1e-6);
        // Pole: semi-minor axis.
        let x = geodetic_to_ecef(
            LatLonAlt {
                lat_deg: 90.0,
                lon_deg: 0.0,
                alt_m: 0.0,
            },
            Ellipsoid::WGS84,
        );
        assert!((x.z - 6_356_752.314_245).abs() < 1e-3);
    }

    #[test]
    fn roundtrip_geodetic() {
        for &(lat, lon, alt) in &[
            (1.27, 103.8, 0.0),
            (51.5, -0.12, 120.0),
            (78.2, 15.6, 35.0),
            (-33.9, 151.2, -5.0),
        ] {
            let p = LatLonAlt {
                lat_deg: lat,
                lon_deg: lon,
                alt_m: alt,
            };
            let q = ecef_to_geodetic(geodetic_to_ecef(p, Ellipsoid::WGS84), Ellipsoid::WGS84);
            assert!((q.lat_deg - lat).abs() < 1e-11);
            assert!((q.lon_deg - lon).abs() < 1e-11);
            assert!((q.alt_m - alt).abs() < 1e-6);
        }
    }

    #[test]
    fn enu_axes_point_the_right_way() {
        let f = GeoFrame::new(LatLonAlt {
            lat_deg: 1.27,
            lon_deg: 103.8,
            alt_m: 0.0,
        });
        let north = f.to_enu(LatLonAlt {
            lat_deg: 1.28,
            lon_deg: 103.8,
            alt_m: 0.0,
        });
        assert!(north.north_m > 1100.0 && north.east_m.abs() < 1e-6);
        let east = f.to_enu(LatLonAlt {
            lat_deg: 1.27,
            lon_deg: 103.81,
            alt_m: 0.0,
        });
        assert!(east.east_m > 1100.0 && east.north_m.abs() < 1.0);
    }

    #[test]
    fn local_roundtrip_below_a_millimetre() {
        let f = GeoFrame::new(LatLonAlt {
            lat_deg: 69.6,
            lon_deg: 18.9,
            alt_m: 12.0,
        });
        for &(e, n, h) in &[
            (0.0, 0.0, 0.0),
            (6000.0, 6000.0, 105.0),
            (-10_000.0, 3000.0, 15.0),
        ] {
            let g = f.local_to_geodetic(e, n, h);
            let (e2, n2) = f.lonlat_to_local(g.lon_deg, g.lat_deg);
            assert!((e2 - e).abs() < 1e-3 && (n2 - n).abs() < 1e-3, "{e2} {n2}");
            assert!((g.alt_m - 12.0 - h).abs() < 1e-9);
            let back = f.to_geodetic(f.to_enu(g));
            assert!(
                (back.lat_deg - g.lat_deg).abs() < 1e-10 && (back.alt_m - g.alt_m).abs() < 1e-4
            );
        }
    }
}
