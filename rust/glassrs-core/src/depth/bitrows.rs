//! Rows of a pixel set as bits, 64 pixels to a word (pixel `j` of a row is bit `j % 64` of its
//! word `j / 64`; the bits past the row's end are 0): packing 0/1 bytes, the runs of a row, the
//! positions of its pixels and the pixels with an 8-neighbour in the set. Word operations take the
//! place of a branch per pixel, so that the work follows the words and the set's pixels.

/// The words of a row of `width` pixels.
pub(crate) fn words(width: usize) -> usize {
    width.div_ceil(64)
}

/// A row of 0/1 bytes as bits into `out` (at least `words(m.len())` words; those past the row
/// are cleared).
pub(crate) fn pack_row(m: &[u8], out: &mut [u64]) {
    let mut chunks = m.chunks(64);
    for o in out.iter_mut() {
        *o = chunks.next().map_or(0, pack64);
    }
}

/// Up to 64 bytes of 0/1 as the bits of a word (byte `i` → bit `i`, missing bytes 0): eight bytes
/// at a time, whose low bits one multiplication gathers into its top byte.
#[inline]
fn pack64(m: &[u8]) -> u64 {
    // byte i of x times 2^(56 − 7i) lands on bit 56 + i; no two products share a bit, so no carries
    const GATHER: u64 = 0x0102_0408_1020_4080;
    const ONES: u64 = 0x0101_0101_0101_0101;
    let mut full = [0u8; 64];
    let m = if m.len() == 64 {
        m
    } else {
        full[..m.len()].copy_from_slice(m);
        &full[..]
    };
    let mut b = 0u64;
    for (k, c) in m.chunks_exact(8).enumerate() {
        let x = u64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]) & ONES;
        b |= (x.wrapping_mul(GATHER) >> 56) << (8 * k);
    }
    b
}

/// Column positions of set bits, collected into a buffer with room to spare so that each word
/// is written by eight unconditional stores (a branch per word, not per bit).
pub(crate) struct Positions {
    buf: Vec<u32>,
    len: usize,
}

impl Positions {
    /// Room for the positions of a row of `width` pixels.
    pub(crate) fn new(width: usize) -> Positions {
        Positions { buf: vec![0; width + 64], len: 0 }
    }

    /// The positions collected since the last [`Positions::clear`].
    pub(crate) fn as_slice(&self) -> &[u32] {
        &self.buf[..self.len]
    }

    pub(crate) fn clear(&mut self) {
        self.len = 0;
    }

    /// Appends `base + p` for every set bit `p` of `bits`, lowest first. The caller keeps the
    /// total within the row it was made for (`base + 64 ≤ width + 64` words' worth).
    #[inline]
    pub(crate) fn push_word(&mut self, mut bits: u64, base: u32) {
        let mut n = bits.count_ones() as usize;
        while n > 0 {
            // eight at a time: the extra stores are overwritten by the next word (or unused)
            let at = self.len;
            let Some(dst) = self.buf.get_mut(at..at + 8) else { return };
            for d in dst.iter_mut() {
                *d = base + bits.trailing_zeros();
                bits &= bits.wrapping_sub(1);
            }
            let k = n.min(8);
            self.len += k;
            n -= k;
        }
    }
}

/// Appends the runs [start, end) of a bit row of `width` pixels to `r`; returns how many. In a
/// word `b` whose previous bit is `carry`, runs start at the set bits of `b & !(b << 1 | carry)`
/// and end at those of `!b & (b << 1 | carry)`; `starts` and `ends` are scratch for the row.
pub(crate) fn push_runs(
    bits: &[u64],
    width: usize,
    r: &mut Vec<(u32, u32)>,
    starts: &mut Positions,
    ends: &mut Positions,
) -> u32 {
    starts.clear();
    ends.clear();
    let mut carry = 0u64;
    for (w, &b) in bits.iter().enumerate() {
        let shifted = (b << 1) | carry;
        carry = b >> 63;
        let base = (64 * w) as u32;
        if (b | shifted) != 0 {
            starts.push_word(b & !shifted, base);
            // the bits past the row's end are 0: a run open there ends at the row's end
            ends.push_word(!b & shifted, base);
        }
    }
    if carry != 0 {
        ends.push_word(1, width as u32);
    }
    let (s, e) = (starts.as_slice(), ends.as_slice());
    r.extend(s.iter().copied().zip(e.iter().copied()));
    s.len().min(e.len()) as u32
}

/// The pixels of `row` with one of their 8 neighbours set in `above`, `row` or `below` (each a
/// bit row of the same words; an empty slice for a row outside the image), into `out`.
pub(crate) fn with_neighbour(above: &[u64], row: &[u64], below: &[u64], out: &mut [u64]) {
    let n = row.len();
    let word = |r: &[u64], w: usize| r.get(w).copied().unwrap_or(0);
    for (w, o) in out.iter_mut().enumerate().take(n) {
        // left and right neighbours of a row's word `w`: its bits shifted, with the bits
        // carried over from the words beside it
        let beside = |r: &[u64]| {
            let x = word(r, w);
            let prev = if w > 0 { word(r, w - 1) } else { 0 };
            (x << 1) | (prev >> 63) | (x >> 1) | (word(r, w + 1) << 63)
        };
        let across = word(above, w) | word(below, w) | beside(above) | beside(below);
        *o = row[w] & (across | beside(row));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rnd_bytes(n: usize, seed: &mut u64, dense: u64) -> Vec<u8> {
        (0..n)
            .map(|_| {
                *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((*seed >> 58) < dense) as u8
            })
            .collect()
    }

    fn plain_runs(m: &[u8]) -> Vec<(u32, u32)> {
        let mut want = Vec::new();
        let mut j = 0;
        while j < m.len() {
            if m[j] == 1 {
                let s = j;
                while j < m.len() && m[j] == 1 {
                    j += 1;
                }
                want.push((s as u32, j as u32));
            } else {
                j += 1;
            }
        }
        want
    }

    #[test]
    fn runs_and_positions_match_a_plain_scan() {
        let mut x = 12345u64;
        for n in [1usize, 7, 8, 9, 31, 63, 64, 65, 100, 128, 129, 640] {
            for dense in [0u64, 3, 32, 60, 64] {
                let m = rnd_bytes(n, &mut x, dense);
                let mut bits = vec![0u64; words(n)];
                pack_row(&m, &mut bits);
                for j in 0..64 * bits.len() {
                    let b = (bits[j / 64] >> (j % 64)) & 1;
                    assert_eq!(b, m.get(j).copied().unwrap_or(0) as u64, "{n} bit {j}");
                }
                let (mut s, mut e) = (Positions::new(n), Positions::new(n));
                let mut got = Vec::new();
                let c = push_runs(&bits, n, &mut got, &mut s, &mut e);
                let want = plain_runs(&m);
                assert_eq!((got, c as usize), (want.clone(), want.len()), "{m:?}");
                let mut p = Positions::new(n);
                for (w, &b) in bits.iter().enumerate() {
                    p.push_word(b, 64 * w as u32);
                }
                let ones: Vec<u32> = (0..n as u32).filter(|&j| m[j as usize] == 1).collect();
                assert_eq!(p.as_slice(), &ones[..]);
            }
        }
    }

    #[test]
    fn neighbours_match_a_plain_scan() {
        let mut x = 777u64;
        for (w, h) in [(1usize, 1usize), (1, 5), (5, 1), (63, 3), (64, 4), (65, 5), (130, 7)] {
            let m = rnd_bytes(w * h, &mut x, 12);
            let nw = words(w);
            let mut bits = vec![0u64; nw * h];
            for i in 0..h {
                pack_row(&m[i * w..(i + 1) * w], &mut bits[i * nw..(i + 1) * nw]);
            }
            for i in 0..h {
                let row = |k: usize| &bits[k * nw..(k + 1) * nw];
                let above = if i > 0 { row(i - 1) } else { &[] };
                let below = if i + 1 < h { row(i + 1) } else { &[] };
                let mut out = vec![0u64; nw];
                with_neighbour(above, row(i), below, &mut out);
                for j in 0..w {
                    let set = |a: i64, b: i64| {
                        let (ii, jj) = (i as i64 + a, j as i64 + b);
                        ii >= 0
                            && jj >= 0
                            && ii < h as i64
                            && jj < w as i64
                            && m[ii as usize * w + jj as usize] == 1
                    };
                    let any = (-1..=1).any(|a| (-1..=1).any(|b| (a, b) != (0, 0) && set(a, b)));
                    let want = m[i * w + j] == 1 && any;
                    assert_eq!((out[j / 64] >> (j % 64)) & 1 == 1, want, "{w}×{h} ({i}, {j})");
                }
            }
        }
    }
}
