//! The pixel orders of the paper's schedules, as index plans: which samples
//! are references (traced from the root) and, for every other sample, the
//! two samples whose common path it starts from.
//!
//! A plan is a list of [`Step`]s in execution order; a step's sources always
//! come earlier in the list. Plans know indices, not pixels or colours.

/// One sample of a plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Step {
    /// The sample: an index for [`linear_plan`], `(x, y)` packed as
    /// `y * width + x` for [`area_plan`].
    pub at: usize,
    /// `None`: a reference, traced from the root. `Some((a, b))`: start from
    /// the common path of samples `a` and `b`.
    pub from: Option<(usize, usize)>,
    /// Distance in samples between the two sources (the paper's `r`); 0 for
    /// references.
    pub r: usize,
}

/// The linear schedule (paper 5.1) over `n` samples in a row: references
/// every `spacing` samples and at the last sample; each gap bisected, the
/// middle from the two ends (`r = spacing`), recursively (`r = spacing / 2`,
/// ...). With spacing 4 this is the paper's order: the middle pixel from the
/// two references (r = 4), the other two from the middle and the nearer
/// reference (r = 2). Sizes that are not multiples of the spacing work: the
/// last gap is shorter.
///
/// # Panics
/// If `spacing < 1`.
pub fn linear_plan(n: usize, spacing: usize) -> Vec<Step> {
    assert!(spacing >= 1, "spacing is at least 1");
    let mut out = Vec::with_capacity(n);
    if n == 0 {
        return out;
    }
    let mut refs: Vec<usize> = (0..n).step_by(spacing).collect();
    if *refs.last().expect("n > 0") != n - 1 {
        refs.push(n - 1);
    }
    for (k, &r) in refs.iter().enumerate() {
        out.push(Step {
            at: r,
            from: None,
            r: 0,
        });
        if k > 0 {
            bisect(refs[k - 1], r, 1, 0, &mut out);
        }
    }
    out
}

/// Samples strictly between `a` and `b` (indices `a + i * stride +
/// offset`-free: plain indices times `stride`, plus `offset`), middle first.
fn bisect(a: usize, b: usize, stride: usize, offset: usize, out: &mut Vec<Step>) {
    if b - a < 2 {
        return;
    }
    let m = (a + b) / 2;
    out.push(Step {
        at: m * stride + offset,
        from: Some((a * stride + offset, b * stride + offset)),
        r: b - a,
    });
    bisect(a, m, stride, offset, out);
    bisect(m, b, stride, offset, out);
}

/// The area schedule (paper 5.2) over a `width x height` block of samples:
/// base rows every `spacing` rows (and the last row) by the linear
/// schedule; between two base rows, the middle row's samples at the
/// reference columns from the samples above and below (distance =
/// the row gap), then the rest of that row by bisection within the row;
/// rows between a base row and a middle row from the samples directly above
/// and below, recursively. With spacing 4 on a 5x5 block this is the order of
/// the paper (`docs/PAPER.md`) with its two misprints corrected: 8 = (6,7),
/// 11 = (1,6).
///
/// # Panics
/// If `spacing < 1`.
pub fn area_plan(width: usize, height: usize, spacing: usize) -> Vec<Step> {
    assert!(spacing >= 1, "spacing is at least 1");
    let mut out = Vec::with_capacity(width * height);
    if width == 0 || height == 0 {
        return out;
    }
    let idx = |x: usize, y: usize| y * width + x;
    let row = linear_plan(width, spacing);
    let ref_cols: Vec<usize> = row.iter().filter(|s| s.from.is_none()).map(|s| s.at).collect();
    let mut base: Vec<usize> = (0..height).step_by(spacing).collect();
    if *base.last().expect("height > 0") != height - 1 {
        base.push(height - 1);
    }
    let emit_row = |y: usize, out: &mut Vec<Step>| {
        for s in &row {
            out.push(Step {
                at: idx(s.at, y),
                from: s.from.map(|(a, b)| (idx(a, y), idx(b, y))),
                r: s.r,
            });
        }
    };
    for (k, &yb) in base.iter().enumerate() {
        emit_row(yb, &mut out);
        if k == 0 {
            continue;
        }
        let ya = base[k - 1];
        if yb - ya < 2 {
            continue;
        }
        // The middle row: reference columns from above and below, then the
        // rest of the row by bisection between those columns.
        let ym = (ya + yb) / 2;
        for &x in &ref_cols {
            out.push(Step {
                at: idx(x, ym),
                from: Some((idx(x, ya), idx(x, yb))),
                r: yb - ya,
            });
        }
        for w in ref_cols.windows(2) {
            bisect(w[0], w[1], 1, ym * width, &mut out);
        }
        // Rows between: each sample from the samples above and below.
        vertical(ya, ym, width, &mut out);
        vertical(ym, yb, width, &mut out);
    }
    out
}

/// Rows strictly between rows `a` and `b`, every sample from the samples
/// directly above and below, middle row first.
fn vertical(a: usize, b: usize, width: usize, out: &mut Vec<Step>) {
    if b - a < 2 {
        return;
    }
    let m = (a + b) / 2;
    for x in 0..width {
        out.push(Step {
            at: m * width + x,
            from: Some((a * width + x, b * width + x)),
            r: b - a,
        });
    }
    vertical(a, m, width, out);
    vertical(m, b, width, out);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every sample exactly once, every source earlier, for many sizes.
    fn check(plan: &[Step], n: usize) {
        let mut seen = vec![false; n];
        for s in plan {
            if let Some((a, b)) = s.from {
                assert!(seen[a] && seen[b], "sources of {s:?} come earlier");
            }
            assert!(!seen[s.at], "{s:?} planned twice");
            seen[s.at] = true;
        }
        assert!(seen.iter().all(|&x| x), "every sample planned");
    }

    #[test]
    fn linear_is_the_papers_order_for_spacing_4() {
        let p = linear_plan(5, 4);
        let step = |at, from, r| Step { at, from, r };
        let want = vec![
            step(0, None, 0),
            step(4, None, 0),
            step(2, Some((0, 4)), 4),
            step(1, Some((0, 2)), 2),
            step(3, Some((2, 4)), 2),
        ];
        assert_eq!(p, want);
    }

    #[test]
    fn plans_cover_every_size() {
        for spacing in [1, 2, 4, 8] {
            for n in 0..40 {
                check(&linear_plan(n, spacing), n);
            }
            for (w, h) in [(1, 1), (5, 5), (17, 9), (6, 7), (65, 65), (3, 30)] {
                check(&area_plan(w, h, spacing), w * h);
            }
        }
    }

    #[test]
    fn area_is_the_papers_order_for_a_5x5_block() {
        // The paper numbers the 25 pixels of a block (docs/PAPER.md); (col,
        // row) -> number.
        let at = |c: usize, r: usize| r * 5 + c;
        let p = area_plan(5, 5, 4);
        let pos = |i: usize| p.iter().position(|s| s.at == i).expect("planned");
        let src = |i: usize| p[pos(i)].from;
        // Base rows by the linear schedule: 1 B, 2 B, 3 (1,2), 4 (1,3), 5 (2,3).
        assert_eq!(src(at(0, 0)), None);
        assert_eq!(src(at(4, 0)), None);
        assert_eq!(src(at(2, 0)), Some((at(0, 0), at(4, 0))));
        assert_eq!(src(at(1, 0)), Some((at(0, 0), at(2, 0))));
        assert_eq!(src(at(3, 0)), Some((at(2, 0), at(4, 0))));
        assert_eq!(
            src(at(2, 4)),
            Some((at(0, 4), at(4, 4))),
            "8 = (6,7), the corrected misprint"
        );
        // 11 = (1,6) corrected, 12 = (2,7), 13 = (11,12), 14 = (11,13), 15 = (12,13).
        assert_eq!(
            src(at(0, 2)),
            Some((at(0, 0), at(0, 4))),
            "11 = (1,6), the corrected misprint"
        );
        assert_eq!(src(at(4, 2)), Some((at(4, 0), at(4, 4))));
        assert_eq!(src(at(2, 2)), Some((at(0, 2), at(4, 2))));
        assert_eq!(src(at(1, 2)), Some((at(0, 2), at(2, 2))));
        assert_eq!(src(at(3, 2)), Some((at(2, 2), at(4, 2))));
        // Rows 1 and 3 from above and below: 16 = (1,11), 17 = (4,14), 23 = (8,13).
        assert_eq!(src(at(0, 1)), Some((at(0, 0), at(0, 2))));
        assert_eq!(src(at(1, 1)), Some((at(1, 0), at(1, 2))));
        assert_eq!(src(at(2, 3)), Some((at(2, 2), at(2, 4))));
        // Rows 1 and 3 come last.
        assert!(pos(at(2, 2)) < pos(at(0, 1)) && pos(at(2, 2)) < pos(at(4, 3)));
    }
}
