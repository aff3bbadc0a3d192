//! The Levitus (1982) world ocean climatology from netCDF-3: temperature,
//! salinity and sound speed on the 1-degree grid, as isosurface solids.
//!
//! The file holds `TEMP` and `SALT` (float32, `[depth, lat, lon]`, land the
//! fill value -1e10) with coordinate variables named after their dimensions
//! (in the Ferret file `XAXLEVITR`, `YAXLEVITR`, `ZAXLEVITR`). Sound speed is
//! not in the file: [`mackenzie`] computes it from T, S and depth.
//!
//! World coordinates of an [`Ocean::grid`]: x = longitude x cos(mid
//! latitude) and y = latitude, both in degrees of latitude (about 111 km), so
//! the map keeps its shape; z = minus the standard-level index times
//! [`GridOptions::level_height`]: the vertical axis is the level number, not
//! metres (0, 10, ..., 5000 m are 20 equal steps), a stretch that gives the
//! thin, structure-rich upper layers as much room as the deep ones. Land is
//! a mask (outside the solid, see `field`). The 1-degree grid is refined by
//! [`GridOptions::refine`] with Catmull-Rom splines along each axis (samples
//! and mask alike), then interpolated trilinearly.
//!
//! Not here: time (the climatology is the annual mean), other variables.

use std::path::Path;

use netcdf3::FileReader;

use crate::error::{Error, ErrorKind};
use crate::field::{Grid, IsoOptions, Isosurface, Side};

/// A longitude/latitude window, degrees (inclusive, on sample centres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Region {
    /// Westmost and eastmost longitude, degrees east (0..360 or beyond, as
    /// the file's axis runs: Levitus runs 20.5..379.5).
    pub lon: (f64, f64),
    /// Southmost and northmost latitude, degrees north.
    pub lat: (f64, f64),
}

/// The Sea of Japan window of the paper's fields (about 127-142 E, 33-52 N)
/// widened by half a degree so that the 1-degree cell centres cover it:
/// 126.5..142.5 E, 32.5..52.5 N (17 x 21 samples).
pub const SEA_OF_JAPAN: Region = Region {
    lon: (126.5, 142.5),
    lat: (32.5, 52.5),
};

/// A quantity of the climatology.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Potential temperature, degrees C (`TEMP`).
    Temperature,
    /// Salinity, practical salinity units (`SALT`).
    Salinity,
    /// Speed of sound, m/s, from T, S and depth by [`mackenzie`].
    SoundSpeed,
}

/// How an [`Ocean`] becomes a grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridOptions {
    /// World height of one standard level (degrees of latitude).
    pub level_height: f64,
    /// Catmull-Rom refinement per axis (x, y, z); 1 keeps the samples.
    pub refine: [usize; 3],
}

impl Default for GridOptions {
    /// Level height 0.42 (20 levels about 8 degree-units deep, 40 % of the
    /// Sea of Japan's north-south extent), refinement 4.
    fn default() -> Self {
        GridOptions {
            level_height: 0.42,
            refine: [4; 3],
        }
    }
}

/// A window of the climatology.
///
/// Invariants (enforced by [`read_levitus`]): at least 2 samples on each
/// axis; longitude and latitude evenly spaced and increasing; depths
/// increasing; `temperature` and `salinity` hold `depth.len() * lat.len() *
/// lon.len()` values, longitude fastest, NaN on land.
#[derive(Clone, Debug)]
pub struct Ocean {
    source_name: String,
    lon: Vec<f64>,
    lat: Vec<f64>,
    depth: Vec<f64>,
    temperature: Vec<f32>,
    salinity: Vec<f32>,
}

/// Speed of sound in sea water, m/s, by Mackenzie (1981), "Nine-term
/// equation for sound speed in the oceans", J. Acoust. Soc. Am. 70, 807.
/// `t` in degrees C, `s` in practical salinity units, `depth` in metres.
/// Stated validity: T 2..30 C, S 25..40, depth 0..8000 m (standard error
/// 0.07 m/s); outside it (the Sea of Japan's deep water is near 0 C) it is
/// an extrapolation of a smooth polynomial.
pub fn mackenzie(t: f64, s: f64, depth: f64) -> f64 {
    1448.96 + 4.591 * t - 5.304e-2 * t * t
        + 2.374e-4 * t * t * t
        + 1.340 * (s - 35.0)
        + 1.630e-2 * depth
        + 1.675e-7 * depth * depth
        - 1.025e-2 * t * (s - 35.0)
        - 7.139e-13 * t * depth * depth * depth
}

/// Read the window `region` of a Levitus netCDF-3 file (the full Ferret
/// file or a crop of it with the same variables).
///
/// # Errors
/// `ErrorKind::Format` when the file is not netCDF-3 or lacks `TEMP`,
/// `SALT` or their coordinate variables, or they have the wrong shape;
/// `ErrorKind::Options` when the window holds fewer than 2 samples on an
/// axis; `ErrorKind::Empty` when it is all land; each names the file.
pub fn read_levitus(path: impl AsRef<Path>, region: &Region) -> Result<Ocean, Error> {
    let path = path.as_ref();
    let name = path.display().to_string();
    let fmt = |m: String| Error::new(name.clone(), ErrorKind::Format(m));
    // The header's counts against the file's size first: the netcdf3
    // crate allocates what they declare.
    {
        let f = std::fs::File::open(path).map_err(|e| Error::new(name.clone(), ErrorKind::Io(e)))?;
        let len = f
            .metadata()
            .map_err(|e| Error::new(name.clone(), ErrorKind::Io(e)))?
            .len();
        crate::netcdf_header::check(std::io::BufReader::new(f), len)
            .map_err(|m| fmt(format!("netCDF-3 header: {m}")))?;
    }
    let mut r = FileReader::open(path).map_err(|e| match e {
        netcdf3::error::ReadError::IOErrorKind(k) => Error::new(name.clone(), ErrorKind::Io(k.into())),
        other => fmt(format!("cannot read as netCDF-3: {other}")),
    })?;
    let dims = r
        .data_set()
        .get_var("TEMP")
        .ok_or_else(|| fmt("no variable TEMP".into()))?
        .dim_names();
    if dims.len() != 3 {
        return Err(fmt(format!("TEMP has dimensions {dims:?}; expected [depth, lat, lon]")));
    }
    let mut read_f64 = |v: &str| -> Result<Vec<f64>, Error> {
        match r.data_set().var_data_type(v) {
            Some(netcdf3::DataType::F64) => r.read_var_f64(v),
            Some(netcdf3::DataType::F32) => r.read_var_f32(v).map(|x| x.into_iter().map(f64::from).collect()),
            _ => return Err(fmt(format!("no float coordinate variable {v}"))),
        }
        .map_err(|e| fmt(format!("reading {v}: {e}")))
    };
    let depth = read_f64(&dims[0])?;
    let lat = read_f64(&dims[1])?;
    let lon = read_f64(&dims[2])?;
    let mut read_field = |v: &str| -> Result<Vec<f32>, Error> {
        let var = r.data_set().get_var(v).ok_or_else(|| fmt(format!("no variable {v}")))?;
        if var.dim_names() != dims {
            return Err(fmt(format!("{v} has dimensions {:?}, TEMP {dims:?}", var.dim_names())));
        }
        let fill = var.get_attr_f32("_FillValue").and_then(|f| f.first().copied());
        let data = r.read_var_f32(v).map_err(|e| fmt(format!("reading {v}: {e}")))?;
        // Land is the fill value (-1e10); anything absurdly large is missing too.
        Ok(data
            .into_iter()
            .map(|x| {
                if Some(x) == fill || !x.is_finite() || x.abs() > 1e9 {
                    f32::NAN
                } else {
                    x
                }
            })
            .collect())
    };
    let temp = read_field("TEMP")?;
    let salt = read_field("SALT")?;
    if temp.len() != depth.len() * lat.len() * lon.len() {
        return Err(fmt(format!(
            "TEMP has {} values for {} x {} x {}",
            temp.len(),
            depth.len(),
            lat.len(),
            lon.len()
        )));
    }
    let pick = |axis: &[f64], (lo, hi): (f64, f64)| -> Vec<usize> {
        (0..axis.len())
            .filter(|&i| axis[i] >= lo - 1e-9 && axis[i] <= hi + 1e-9)
            .collect()
    };
    let xi = pick(&lon, region.lon);
    let yi = pick(&lat, region.lat);
    let opt = |m: String| Error::new(name.clone(), ErrorKind::Options(m));
    if xi.len() < 2 || yi.len() < 2 || depth.len() < 2 {
        return Err(opt(format!(
            "region {region:?} holds {} x {} samples (at least 2 x 2 needed)",
            xi.len(),
            yi.len()
        )));
    }
    let even = |a: &[f64], idx: &[usize]| {
        let d = a[idx[1]] - a[idx[0]];
        d > 0.0
            && idx
                .windows(2)
                .all(|w| w[1] == w[0] + 1 && ((a[w[1]] - a[w[0]]) - d).abs() < 1e-6 * d.abs())
    };
    if !even(&lon, &xi) || !even(&lat, &yi) || !depth.windows(2).all(|w| w[1] > w[0]) {
        return Err(fmt(
            "longitudes and latitudes must be evenly spaced and increasing, depths increasing".into(),
        ));
    }
    let (nx, ny) = (lon.len(), lat.len());
    let crop = |v: &[f32]| -> Vec<f32> {
        let mut out = Vec::with_capacity(depth.len() * yi.len() * xi.len());
        for k in 0..depth.len() {
            for &j in &yi {
                for &i in &xi {
                    out.push(v[(k * ny + j) * nx + i]);
                }
            }
        }
        out
    };
    let ocean = Ocean {
        temperature: crop(&temp),
        salinity: crop(&salt),
        lon: xi.iter().map(|&i| lon[i]).collect(),
        lat: yi.iter().map(|&j| lat[j]).collect(),
        depth,
        source_name: name.clone(),
    };
    if ocean.temperature.iter().all(|v| v.is_nan()) {
        return Err(Error::new(
            name,
            ErrorKind::Empty(format!("region {region:?} is all land")),
        ));
    }
    Ok(ocean)
}

impl Ocean {
    /// Longitudes of the samples, degrees east.
    pub fn lon(&self) -> &[f64] {
        &self.lon
    }

    /// Latitudes of the samples, degrees north.
    pub fn lat(&self) -> &[f64] {
        &self.lat
    }

    /// Depths of the standard levels, metres.
    pub fn depth(&self) -> &[f64] {
        &self.depth
    }

    /// The samples of `q`, `[depth, lat, lon]` with longitude fastest, NaN
    /// on land. O(n).
    pub fn values(&self, q: Quantity) -> Vec<f32> {
        match q {
            Quantity::Temperature => self.temperature.clone(),
            Quantity::Salinity => self.salinity.clone(),
            Quantity::SoundSpeed => {
                let per_level = self.lon.len() * self.lat.len();
                self.temperature
                    .iter()
                    .zip(&self.salinity)
                    .enumerate()
                    .map(|(i, (&t, &s))| mackenzie(t as f64, s as f64, self.depth[i / per_level]) as f32)
                    .collect()
            }
        }
    }

    /// Smallest and largest sea value of `q`.
    pub fn range(&self, q: Quantity) -> (f32, f32) {
        self.values(q)
            .into_iter()
            .filter(|v| !v.is_nan())
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)))
    }

    /// `q` as a refined grid in the world coordinates of the module docs,
    /// land masked. O(n * refine^3).
    ///
    /// # Errors
    /// `ErrorKind::Options` for a level height that is not finite and
    /// positive.
    pub fn grid(&self, q: Quantity, opts: &GridOptions) -> Result<Grid, Error> {
        if !(opts.level_height.is_finite() && opts.level_height > 0.0) {
            return Err(Error::new(
                self.source_name.clone(),
                ErrorKind::Options(format!("level height {} must be positive", opts.level_height)),
            ));
        }
        let (nx, ny, nz) = (self.lon.len(), self.lat.len(), self.depth.len());
        let v = self.values(q);
        // Grid z runs upwards: grid layer 0 is the deepest level.
        let mut values = Vec::with_capacity(v.len());
        for kz in 0..nz {
            let level = nz - 1 - kz;
            values.extend_from_slice(&v[level * nx * ny..(level + 1) * nx * ny]);
        }
        let mid = (self.lat[0] + self.lat[ny - 1]) * 0.5;
        let kx = mid.to_radians().cos();
        let origin = [self.lon[0] * kx, self.lat[0], -((nz - 1) as f64) * opts.level_height];
        let spacing = [
            (self.lon[1] - self.lon[0]) * kx,
            self.lat[1] - self.lat[0],
            opts.level_height,
        ];
        let grid = Grid::new([nx, ny, nz], origin, spacing, values, &self.source_name)?;
        Ok(grid.resample_catmull_rom(opts.refine))
    }

    /// The isosurface of `q` at `iso` (`side` solid), land outside.
    ///
    /// # Errors
    /// As [`Ocean::grid`], and `ErrorKind::IsoOutOfRange` when `iso` lies
    /// outside the sea values of `q` in this window.
    pub fn isosurface(
        &self,
        q: Quantity,
        iso: f64,
        side: Side,
        colour: [u8; 3],
        opts: &GridOptions,
    ) -> Result<Isosurface, Error> {
        let (lo, hi) = self.range(q);
        if !(iso >= lo as f64 && iso <= hi as f64) {
            return Err(Error::new(
                self.source_name.clone(),
                ErrorKind::IsoOutOfRange {
                    iso,
                    min: lo as f64,
                    max: hi as f64,
                },
            ));
        }
        let grid = self.grid(q, opts)?;
        let o = IsoOptions {
            iso,
            side,
            colour,
            clip: None,
        };
        Isosurface::new(&grid, &o, &self.source_name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mackenzie_check_value() {
        // Mackenzie (1981) gives 1550.744 m/s at 25 C, 35, 1000 m.
        assert!((mackenzie(25.0, 35.0, 1000.0) - 1550.744).abs() < 0.01);
        // Surface, 10 C, 35: about 1490 m/s.
        assert!((mackenzie(10.0, 35.0, 0.0) - 1489.8).abs() < 0.2);
    }

    /// A tiny synthetic climatology written as netCDF-3 with the crate's
    /// writer: 4 x 3 x 3, one land column.
    fn write_tiny(path: &Path, with_salt: bool) {
        use netcdf3::{DataSet, FileWriter, Version};
        let mut ds = DataSet::new();
        ds.add_fixed_dim("X", 4).unwrap();
        ds.add_fixed_dim("Y", 3).unwrap();
        ds.add_fixed_dim("Z", 3).unwrap();
        ds.add_var_f64("X", &["X"]).unwrap();
        ds.add_var_f64("Y", &["Y"]).unwrap();
        ds.add_var_f64("Z", &["Z"]).unwrap();
        ds.add_var_f32("TEMP", &["Z", "Y", "X"]).unwrap();
        ds.add_var_attr_f32("TEMP", "_FillValue", vec![-1e10]).unwrap();
        if with_salt {
            ds.add_var_f32("SALT", &["Z", "Y", "X"]).unwrap();
        }
        let mut t = Vec::new();
        for k in 0..3 {
            for j in 0..3 {
                for i in 0..4 {
                    t.push(if i == 3 && j == 2 {
                        -1e10
                    } else {
                        20.0 - 5.0 * k as f32 + i as f32
                    });
                }
            }
        }
        let mut w = FileWriter::open(path).unwrap();
        w.set_def(&ds, Version::Classic, 0).unwrap();
        w.write_var_f64("X", &[130.5, 131.5, 132.5, 133.5]).unwrap();
        w.write_var_f64("Y", &[40.5, 41.5, 42.5]).unwrap();
        w.write_var_f64("Z", &[0.0, 100.0, 500.0]).unwrap();
        w.write_var_f32("TEMP", &t).unwrap();
        if with_salt {
            w.write_var_f32("SALT", &[34.0; 36]).unwrap();
        }
        w.close().unwrap();
    }

    fn tmp(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("octree-sources-{}-{name}", std::process::id()))
    }

    #[test]
    fn reads_masks_and_builds_conservatively() {
        let p = tmp("tiny.nc");
        write_tiny(&p, true);
        let all = Region {
            lon: (0.0, 360.0),
            lat: (-90.0, 90.0),
        };
        let o = read_levitus(&p, &all).unwrap();
        assert_eq!((o.lon().len(), o.lat().len(), o.depth().len()), (4, 3, 3));
        assert!(o.values(Quantity::Temperature)[11].is_nan(), "land is NaN");
        assert_eq!(o.range(Quantity::Temperature), (10.0, 23.0));
        let c = o.values(Quantity::SoundSpeed)[0];
        assert!((c as f64 - mackenzie(20.0, 34.0, 0.0)).abs() < 1e-3);
        let opts = GridOptions {
            level_height: 0.5,
            refine: [2, 2, 2],
        };
        let s = o
            .isosurface(Quantity::Temperature, 16.0, Side::Above, [0, 0, 255], &opts)
            .unwrap();
        let counts = crate::testing::check_conservative(&s, |q| s.contains(q), 4, 3);
        assert!(counts[0] > 0, "{counts:?}");
        let e = o
            .isosurface(Quantity::Salinity, 35.0, Side::Above, [0; 3], &opts)
            .unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::IsoOutOfRange { .. }));
        assert!(e.to_string().contains("tiny.nc"), "{e}");
        std::fs::remove_file(&p).ok();
    }

    #[test]
    fn missing_variables_and_bad_files_name_the_file() {
        let p = tmp("nosalt.nc");
        write_tiny(&p, false);
        let e = read_levitus(&p, &SEA_OF_JAPAN).unwrap_err();
        assert!(
            e.to_string().contains("nosalt.nc") && e.to_string().contains("SALT"),
            "{e}"
        );
        std::fs::write(&p, b"CDF\x01garbage").unwrap();
        let e = read_levitus(&p, &SEA_OF_JAPAN).unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Format(_)), "{e}");
        std::fs::remove_file(&p).ok();
    }
}
