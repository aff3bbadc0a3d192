//! The fan of pixel rays (`octree_trace::fan`) on every SIMD path this CPU
//! has equals `fan_one`, ray by ray and bit by bit (unit directions, points
//! on the main planes, start, octant, misses, errors), for camera-like fans
//! from outside and inside the cube, directions along axes and planes,
//! `-0.0`, tiny and huge components, ties between axes, zero and
//! non-finite directions, and lengths that leave a partial step.

use octree_trace::fan::{FAN_LANES, fan, fan_one};
use octree_trace::testing::{SplitMix64, simd_paths};
use octree_trace::{IndexRay, RayError};

/// Everything a ray holds, as bits.
fn key(r: &Result<IndexRay, RayError>) -> String {
    match r {
        Err(e) => format!("{e:?}"),
        Ok(r) => format!(
            "{} {} {:?} {:?} {} {:?} {:?}",
            r.main(),
            r.octant(),
            r.planes(),
            r.start(),
            r.misses(),
            r.origin().map(f64::to_bits),
            r.dir().map(f64::to_bits)
        ),
    }
}

fn directions(rng: &mut SplitMix64, n: usize) -> Vec<[f64; 3]> {
    let special = [
        0.0,
        -0.0,
        1.0,
        -1.0,
        0.5,
        1e-300,
        -1e-310,
        1e300,
        f64::MIN_POSITIVE,
        f64::NAN,
        f64::INFINITY,
        -f64::INFINITY,
    ];
    (0..n)
        .map(|k| match k % 5 {
            // Camera-like: a forward axis plus a small spread.
            0 | 1 => [rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), -1.0],
            2 => [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)],
            // Ties between axes and exact axis directions.
            3 => {
                let a = rng.pick(&[1.0, -1.0, 0.0, -0.0, 0.25]);
                [a, rng.pick(&[a, -a, 0.0]), rng.pick(&[a, 1.0, -0.0])]
            }
            _ => [rng.pick(&special), rng.pick(&special), rng.pick(&special)],
        })
        .collect()
}

#[test]
fn every_path_makes_the_same_rays_bit_for_bit() {
    let mut rng = SplitMix64::new(0xfa9);
    let eyes = [
        [24000.0, -9000.0, 20000.0],
        [8192.0, 8192.0, 8192.0],
        [0.0, 100.5, 16384.0],
        [1e9, -1e9, 3.0],
        [-0.0, 5.0, 7.0],
        // On the faces of the cube widened by the start's slack (1e-3 units):
        // the start test's parameter is exactly 0 there.
        [-1e-3, 100.0, 200.0],
        [16384.0 + 1e-3, 50.0, 16384.0 + 1e-3],
        [f64::NAN, 0.0, 0.0],
    ];
    let mut clean = 0;
    for (e, eye) in eyes.into_iter().enumerate() {
        for scale in [1.0, 16384.0 / 3.7, 1e-3] {
            let n = 8 * FAN_LANES * 12 + 5;
            let dirs = directions(&mut rng, n);
            let want: Vec<([f64; 3], Result<IndexRay, RayError>)> =
                dirs.iter().map(|&d| fan_one(eye, scale, d)).collect();
            clean += want.iter().filter(|w| w.1.is_ok()).count();
            for path in simd_paths() {
                for len in [n, FAN_LANES, 3] {
                    let mut units = vec![[0.0; 3]; len];
                    let mut rays = vec![Err(RayError::ZeroDirection); len];
                    fan(path, eye, scale, &dirs[..len], &mut units, &mut rays);
                    for i in 0..len {
                        assert_eq!(
                            units[i].map(f64::to_bits),
                            want[i].0.map(f64::to_bits),
                            "{} eye {e} scale {scale} dir {:?}: unit",
                            path.name(),
                            dirs[i]
                        );
                        assert_eq!(
                            key(&rays[i]),
                            key(&want[i].1),
                            "{} eye {e} scale {scale} dir {:?}",
                            path.name(),
                            dirs[i]
                        );
                    }
                }
            }
        }
    }
    assert!(clean > 2000, "only {clean} clean rays");
}

#[test]
fn fan_one_is_the_float_conversion_of_the_unit_direction() {
    let d = [0.3, -0.4, -1.2];
    let len = (0.09f64 + 0.16 + 1.44).sqrt();
    let (u, r) = fan_one([1.0, 2.0, 3.0], 2.0, d);
    assert_eq!(u, [0.3 / len, -0.4 / len, -1.2 / len]);
    assert_eq!(r, IndexRay::from_float([1.0, 2.0, 3.0], u.map(|c| c * 2.0)));
}
