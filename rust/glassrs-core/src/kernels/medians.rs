//! Medians: the middle value of a slice ([`mid_value`], [`median`]), and a sorting network that
//! orders every column of a block of rows at once ([`sort_columns`]: the medians of many short
//! columns, e.g. one value per ring in each column of a frame, in vector loops along the rows).
//! Values are ordered by `f32::total_cmp`; [`total_key`] maps a value to an integer of the same
//! order, so the network compares integers.

/// The key of `v` whose integer order is that of `f32::total_cmp`: the bit pattern, its other bits
/// flipped where the sign bit is set.
#[inline(always)]
pub fn total_key(v: f32) -> i32 {
    let b = v.to_bits() as i32;
    b ^ (((b >> 31) as u32) >> 1) as i32
}

/// The bit pattern of the value whose [`total_key`] is `k` (the same flip).
#[inline(always)]
pub fn total_key_inv(k: i32) -> i32 {
    k ^ (((k >> 31) as u32) >> 1) as i32
}

/// Each column of `keys` (rows of `w` values, a power of two of them) sorted ascending down
/// the rows: a bitonic sorting network, whose compare-exchanges are a minimum and a maximum of
/// two rows.
#[inline(always)]
pub fn sort_columns(keys: &mut [i32], w: usize) {
    let n = keys.len() / w;
    debug_assert!(n.is_power_of_two() && n * w == keys.len());
    let mut k = 2;
    while k <= n {
        let mut j = k / 2;
        while j > 0 {
            for i in (0..n).filter(|&i| i & j == 0) {
                // rows i and i + j: ascending where bit k of i is clear, descending elsewhere
                let (head, tail) = keys.split_at_mut((i + j) * w);
                let (a, b) = (&mut head[i * w..(i + 1) * w], &mut tail[..w]);
                let up = i & k == 0;
                for (a, b) in a.iter_mut().zip(b.iter_mut()) {
                    let (lo, hi) = ((*a).min(*b), (*a).max(*b));
                    (*a, *b) = if up { (lo, hi) } else { (hi, lo) };
                }
            }
            j /= 2;
        }
        k *= 2;
    }
}

/// Median of the values, [`mid_value`] of them (`buf` is reused); NaN for none.
pub fn median(buf: &mut Vec<f32>, it: impl Iterator<Item = f32>) -> f64 {
    buf.clear();
    buf.extend(it);
    if buf.is_empty() {
        return f64::NAN;
    }
    mid_value(buf) as f64
}

/// The value at position `len / 2` of `v` ordered by `total_cmp` (`v` may be reordered; not
/// empty).
pub fn mid_value(v: &mut [f32]) -> f32 {
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `mid_value` gives the element a full `total_cmp` sort puts at `len / 2`, for
    /// 1 to 20 values, with duplicates, zeros of both signs, negatives, infinities, NaN.
    #[test]
    fn mid_value_is_the_middle_of_the_sorted_values() {
        let mut seed = 5u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 33) as u32
        };
        // (the first 7 without a sign bit)
        let pick = [0.0, 1.0, 2.5, f32::INFINITY, f32::NAN, 1e-30, 7.0, -0.0, -3.0];
        for n in 1..=20 {
            for trial in 0..300 {
                let v: Vec<f32> = (0..n)
                    .map(|_| {
                        let u = next();
                        // every third trial draws from the special values (only positive ones
                        // half the time), the others from 64 positive levels (many duplicates)
                        if trial % 3 == 0 {
                            let k = (u as usize) % if trial % 2 == 0 { 7 } else { pick.len() };
                            pick[k]
                        } else {
                            (u % 64) as f32 * 0.25
                        }
                    })
                    .collect();
                let mut sorted = v.clone();
                sorted.sort_by(|a, b| a.total_cmp(b));
                let want = sorted[n / 2];
                let got = mid_value(&mut v.clone());
                assert_eq!(got.to_bits(), want.to_bits(), "{v:?}");
            }
        }
    }

    /// Each column of rows sorted by the sorting network on [`total_key`]s holds the column's
    /// values in the order of `total_cmp`, bit for bit (signed zeros, infinities, NaN of either
    /// sign, duplicates), for every power of two of rows up to 32 and widths 1–37.
    #[test]
    fn sorted_columns_are_in_total_order() {
        let mut seed = 17u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let pick =
            [0.0, -0.0, 1.0, -1.0, 2.5, f32::INFINITY, f32::NEG_INFINITY, f32::NAN, -f32::NAN, 1e-30, -1e-38];
        for rows in [1, 2, 4, 8, 16, 32] {
            for w in 1..=37 {
                let v: Vec<f32> = (0..rows * w)
                    .map(|_| {
                        let u = next();
                        if u < 0.3 {
                            pick[(next() * pick.len() as f64) as usize]
                        } else {
                            ((next() * 64.0).floor() as f32 - 20.0) * 0.25
                        }
                    })
                    .collect();
                let mut keys: Vec<i32> = v.iter().map(|&x| total_key(x)).collect();
                sort_columns(&mut keys, w);
                for l in 0..w {
                    let mut col: Vec<f32> = (0..rows).map(|r| v[r * w + l]).collect();
                    col.sort_by(|a, b| a.total_cmp(b));
                    let got: Vec<u32> = (0..rows).map(|r| total_key_inv(keys[r * w + l]) as u32).collect();
                    let want: Vec<u32> = col.iter().map(|x| x.to_bits()).collect();
                    assert_eq!(got, want, "{rows} rows, width {w}, column {l}");
                }
            }
        }
    }
}
