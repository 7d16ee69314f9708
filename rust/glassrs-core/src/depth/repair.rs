//! Depth repair inside glass (Zhang et al. 2024, §3.3, Eq. 4–5).
//!
//! Two steps, in this order:
//! 1. **Small defects**: every 8-connected component of holes (no depth) outside the void set with
//!    at most `median_max_hole_px` pixels is filled from the outside in, each pixel taking the median
//!    of the valid depths among its 8 neighbours (a pass fills the pixels that have at least one valid
//!    neighbour; passes repeat until the component is full).
//! 2. **Large voids**: every pixel of the void set — the glass mask (dilated by `mask_margin_px`),
//!    either all of it (`replace_glass_depth`, the default: depth seen through glass is wrong by
//!    centimetres to metres) or only its holes — gets the depth interpolated from the nearest valid
//!    depth outside the void set in each of the four directions, weighted by distance:
//!
//!    `P = [(d_A + d_D)(d_W·P_S + d_S·P_W)/(d_W + d_S) + (d_W + d_S)(d_D·P_A + d_A·P_D)/(d_A + d_D)] / (d_W + d_S + d_A + d_D)`
//!
//!    with W / S up / down, A / D left / right, d the pixel distances and P the boundary depths: a
//!    linear interpolation along each axis, the axis with the shorter span weighted more. A pair
//!    with one side missing (the image border, or nothing valid before `max_search_px`) takes the
//!    side it has, as if mirrored (span 2·d); a pixel with no side at all stays a hole.
//!
//! Holes are 0 in uint16 images and 0 / non-finite in float images; holes the repair cannot fill
//! are 0 in the output.
//!
//! # How it runs
//!
//! The work follows the sets as runs of pixels along rows and as bit rows (64 pixels a word, see
//! `bitrows`), so that it costs one pass over the image plus work in proportion to the pixels to
//! fill. The whole repair runs on one worker of the thread pool (its parallel steps start from
//! inside the pool):
//! - one pass over blocks of rows (in parallel) copies the input to the output and writes the holes
//!   and the void pixels of each row as 0/1 bytes (loops built for the CPU), packed into bit rows:
//!   the holes' bit rows are kept, the void pixels' become runs (read off the words' changes).
//!   Mask dilation, when asked, comes first: a row sweep, then counts over a sliding window of
//!   rows. Depths are then read from the input where needed (0 in the void set), with the depths
//!   the median step gave kept aside at full precision (found by the rank of a fill bitmap);
//! - the holes with no hole among their 8 neighbours are found for whole words at a time (each is a
//!   component of its own); only the others are labelled into 8-connected components, by a
//!   union–find over their runs. The pixels of the small components get their medians pass by
//!   pass: a pass gathers the neighbours of all its pixels (the first from the input alone), and
//!   one branch-free loop across pixels sorts each eight (a sorting network) and picks the median,
//!   as many pixels side by side as a vector holds; no other pixel is visited;
//! - the up and down boundaries come from one sweep each over the void rows (the two in parallel),
//!   keeping per column the boundary of its current vertical stretch of void pixels: only where the
//!   pixel before is not void is there a search, through holes, until a valid depth, the column's
//!   previous void pixel (whose boundary then holds) or the border;
//! - per block of rows (in parallel), each run finds its left and right boundaries the same way
//!   along its row, and its pixels are combined by Eq. 4 in a branch-free loop that vectorises
//!   (built for AVX2 where the CPU has it: the same operations, the same values).

use rayon::prelude::*;

use super::bitrows::{self, Positions};
use crate::error::{Error, Result};

/// A depth pixel type: `u16` (a unit such as millimetres, 0 = no depth) or `f32` (metres, 0 or
/// non-finite = no depth).
pub trait DepthPixel: Copy + Send + Sync + 'static {
    /// The depth as f32, 0 for no depth.
    fn to_depth(self) -> f32;
    /// Back from f32 (0 = no depth).
    fn from_depth(v: f32) -> Self;
    /// The pixel with every "no depth" written as 0: `from_depth(to_depth())`, cheaper where the
    /// type has a single "no depth".
    #[inline]
    fn sanitized(self) -> Self {
        Self::from_depth(self.to_depth())
    }
    /// Whether the pixel has no depth (`to_depth() == 0`).
    #[inline]
    fn is_hole(self) -> bool {
        self.to_depth() == 0.0
    }
    /// One row of [`repair`]'s first pass ([`classify_row`]); the types of the crate run it
    /// built for the CPU.
    #[doc(hidden)]
    fn classify_row(row: Row<'_, Self>, replace: bool) {
        classify_row(row, replace)
    }
    /// `out[x] = from_depth(v[x])` along a row; the types of the crate run it built for the CPU.
    #[doc(hidden)]
    fn from_depths(v: &[f32], out: &mut [Self]) {
        from_depths(v, out)
    }
}

/// The slices of one row of [`repair`]'s first pass: the input and its mask (empty: no mask),
/// and what [`classify_row`] writes.
#[doc(hidden)]
pub struct Row<'a, T> {
    depth: &'a [T],
    mask: &'a [u8],
    out: &'a mut [T],
    hole: &'a mut [u8],
    void: &'a mut [u8],
}

/// The sanitized `depth` into `out`, and as 0/1 bytes the holes outside `mask` into `hole` and
/// (with a mask) the void pixels into `void`: those of `mask` where `replace` or where there is no
/// depth. Loops with no branch, that vectorise.
#[inline(always)]
fn classify_row<T: DepthPixel>(r: Row<'_, T>, replace: bool) {
    for (o, &d) in r.out.iter_mut().zip(r.depth) {
        *o = d.sanitized();
    }
    if r.mask.is_empty() {
        for (h, &d) in r.hole.iter_mut().zip(&*r.out) {
            *h = d.is_hole() as u8;
        }
    } else {
        let cells = r.hole.iter_mut().zip(r.void.iter_mut());
        for ((h, v), (&d, &g)) in cells.zip(r.out.iter().zip(r.mask)) {
            let (x, g) = (d.is_hole(), g != 0);
            *h = (x & !g) as u8;
            *v = (g & (replace | x)) as u8;
        }
    }
}

/// `out[x] = T::from_depth(v[x])`.
#[inline(always)]
fn from_depths<T: DepthPixel>(v: &[f32], out: &mut [T]) {
    for (o, &x) in out.iter_mut().zip(v) {
        *o = T::from_depth(x);
    }
}

built_for_the_cpu! {
    /// [`classify_row`] of uint16 depths, built for the CPU.
    fn classify_row_u16(r: Row<'_, u16>, replace: bool) -> () => classify_row
}

built_for_the_cpu! {
    /// [`classify_row`] of float depths, built for the CPU.
    fn classify_row_f32(r: Row<'_, f32>, replace: bool) -> () => classify_row
}

built_for_the_cpu! {
    /// [`from_depths`] into uint16, built for the CPU.
    fn from_depths_u16(v: &[f32], out: &mut [u16]) -> () => from_depths
}

impl DepthPixel for u16 {
    #[inline]
    fn to_depth(self) -> f32 {
        self as f32
    }
    #[inline]
    fn from_depth(v: f32) -> Self {
        // rounded (v + 0.5, truncated) and clamped to 0 … 65535, NaN to 0; a valid depth never
        // rounds to 0 (no depth). The integer is read off the bits of 2^23 + c, exact for these
        // c, rather than by `as` (whose saturating conversion does not vectorise)
        let c = (v + 0.5).clamp(0.0, 65535.0);
        let c = if c >= 0.0 { c.trunc() } else { 0.0 };
        let c = (c + 8_388_608.0).to_bits() - 0x4b00_0000;
        c.max((v > 0.0) as u32) as u16
    }
    #[inline]
    fn sanitized(self) -> Self {
        self
    }
    #[inline]
    fn is_hole(self) -> bool {
        self == 0
    }
    fn classify_row(row: Row<'_, Self>, replace: bool) {
        classify_row_u16(row, replace)
    }
    fn from_depths(v: &[f32], out: &mut [Self]) {
        from_depths_u16(v, out)
    }
}

impl DepthPixel for f32 {
    #[inline]
    fn to_depth(self) -> f32 {
        if self.is_finite() && self > 0.0 {
            self
        } else {
            0.0
        }
    }
    #[inline]
    fn from_depth(v: f32) -> Self {
        v
    }
    fn classify_row(row: Row<'_, Self>, replace: bool) {
        classify_row_f32(row, replace)
    }
    fn from_depths(v: &[f32], out: &mut [Self]) {
        out[..v.len()].copy_from_slice(v);
    }
}

/// Settings of [`repair`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RepairParams {
    /// Hole components of at most this many pixels are median-filled (0 = no median step).
    pub median_max_hole_px: usize,
    /// Every pixel inside the mask is a void (true), or only its holes (false).
    pub replace_glass_depth: bool,
    /// The mask is dilated by this many pixels (a square) before the fill: mask edges mix glass
    /// and background.
    pub mask_margin_px: usize,
    /// Boundary depths farther than this many pixels are not used (0 = no limit).
    pub max_search_px: usize,
    /// 0: the four sides combined by Eq. 4; p > 0: by inverse-distance weights d^−p instead.
    pub idw_power: f32,
}

impl Default for RepairParams {
    fn default() -> Self {
        RepairParams {
            median_max_hole_px: 64,
            replace_glass_depth: true,
            mask_margin_px: 0,
            max_search_px: 0,
            idw_power: 0.0,
        }
    }
}

/// What [`repair`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RepairStats {
    /// Pixels filled by the median step.
    pub median_filled: usize,
    /// Pixels of the void set.
    pub void_pixels: usize,
    /// Void pixels filled by the boundary interpolation.
    pub void_filled: usize,
}

/// Repair `depth` (row-major `height × width`) inside `mask` (non-zero = glass; an empty slice =
/// no mask, only the median step) into `out` (same length; it may not alias `depth`).
pub fn repair<T: DepthPixel>(
    depth: &[T],
    mask: &[u8],
    width: usize,
    height: usize,
    params: &RepairParams,
    out: &mut [T],
) -> Result<RepairStats> {
    let n = width
        .checked_mul(height)
        .filter(|&n| n > 0)
        .ok_or_else(|| Error::input("depth shape", "a non-empty 2-D image", format!("{height}×{width}")))?;
    if depth.len() != n {
        return Err(Error::input("depth", format!("{n} pixels ({height}×{width})"), depth.len()));
    }
    if !mask.is_empty() && mask.len() != n {
        return Err(Error::input(
            "mask",
            format!("the depth's shape {height}×{width}"),
            format!("{} pixels", mask.len()),
        ));
    }
    if out.len() != n {
        return Err(Error::input("out", format!("{n} pixels"), out.len()));
    }
    // on one worker of the thread pool, so that the parallel steps start from inside it rather
    // than each handing its work over from the calling thread and waiting for it
    Ok(rayon::scope(|_| repair_checked(depth, mask, width, height, params, out)))
}

/// [`repair`] of arguments whose shapes have been checked.
fn repair_checked<T: DepthPixel>(
    depth: &[T],
    mask: &[u8],
    width: usize,
    height: usize,
    params: &RepairParams,
    out: &mut [T],
) -> RepairStats {
    // blocks of about 16 k pixels for the row-parallel passes
    let rows_per = (16_384 / width).max(1);
    let dilated;
    let mask = if !mask.is_empty() && params.mask_margin_px > 0 {
        dilated = dilate(mask, width, height, params.mask_margin_px, rows_per);
        &dilated[..]
    } else {
        mask
    };
    let replace = params.replace_glass_depth;
    let (holes, voids) = prepare(depth, mask, width, replace, rows_per, out);
    let mut at = Depths {
        depth,
        void_mask: if replace && !mask.is_empty() { mask } else { &[] },
        width,
        words: bitrows::words(width),
        fill_bits: Vec::new(),
        fill_rank: Vec::new(),
        filled: Vec::new(),
    };
    let mut stats = RepairStats::default();
    if params.median_max_hole_px > 0 {
        stats.median_filled = median_fill(&mut at, out, &holes, width, height, params.median_max_hole_px);
    }
    if !voids.spans.is_empty() {
        let lim = if params.max_search_px == 0 { f32::MAX } else { params.max_search_px as f32 };
        let (vs, vf) = void_fill(&at, &voids, width, height, lim, params.idw_power, rows_per, out);
        stats.void_pixels = vs;
        stats.void_filled = vf;
    }
    stats
}

/// The runs of a block of rows: its spans, and the number of spans in each of its rows.
type BlockRuns = (Vec<(u32, u32)>, Vec<u32>);

/// Runs [start, end) of a pixel set along the rows: row `i` has `spans[first[i]..first[i + 1]]`,
/// in column order.
struct Runs {
    first: Vec<usize>,
    spans: Vec<(u32, u32)>,
}

impl Runs {
    fn row(&self, i: usize) -> &[(u32, u32)] {
        &self.spans[self.first[i]..self.first[i + 1]]
    }

    /// The runs of consecutive blocks of rows.
    fn concat(blocks: Vec<BlockRuns>, height: usize) -> Runs {
        let mut first = Vec::with_capacity(height + 1);
        let mut total = 0usize;
        for &c in blocks.iter().flat_map(|b| &b.1) {
            first.push(total);
            total += c as usize;
        }
        first.push(total);
        let mut spans = Vec::with_capacity(total);
        for (s, _) in blocks {
            spans.extend_from_slice(&s);
        }
        Runs { first, spans }
    }
}

/// The depths the repair works from: the input, 0 in the void set, with the depths the median
/// step gave its holes.
struct Depths<'a, T> {
    depth: &'a [T],
    /// The (dilated) mask where its pixels are void whatever their depth (`replace_glass_depth`),
    /// else empty: where the void set is holes only, they read 0 anyway.
    void_mask: &'a [u8],
    width: usize,
    /// Words of a bit row ([`bitrows`]).
    words: usize,
    /// The pixels the median step may fill as bit rows (empty: none), per word the number of such
    /// pixels in the words before it, and their depths in row-major order (0 = not yet).
    fill_bits: Vec<u64>,
    fill_rank: Vec<u32>,
    filled: Vec<f32>,
}

impl<T: DepthPixel> Depths<'_, T> {
    /// The depth at row `i`, column `j` (0 = none).
    #[inline]
    fn at(&self, i: usize, j: usize) -> f32 {
        let k = i * self.width + j;
        if !self.void_mask.is_empty() && self.void_mask[k] != 0 {
            return 0.0;
        }
        let d = self.depth[k].to_depth();
        if d > 0.0 {
            d
        } else {
            self.filled_at(i, j)
        }
    }

    /// The depth the median step gave the hole at (`i`, `j`), 0 if none: its place among the
    /// depths is the number of fill pixels before it (the word's rank and the bits below).
    #[inline]
    fn filled_at(&self, i: usize, j: usize) -> f32 {
        let w = i * self.words + j / 64;
        let (Some(&b), Some(&r)) = (self.fill_bits.get(w), self.fill_rank.get(w)) else {
            return 0.0;
        };
        let bit = j % 64;
        if (b >> bit) & 1 == 0 {
            return 0.0;
        }
        let below = (b & ((1u64 << bit) - 1)).count_ones();
        self.filled.get((r + below) as usize).copied().unwrap_or(0.0)
    }

    /// The depth of the input alone at pixel `k` (0 in the void set): what [`Depths::at`] gives
    /// before the median step has filled anything.
    #[inline]
    fn input(&self, k: usize) -> f32 {
        if !self.void_mask.is_empty() && self.void_mask[k] != 0 {
            0.0
        } else {
            self.depth[k].to_depth()
        }
    }
}

/// The sanitized input in `out`, the holes outside the void set as bit rows ([`bitrows`]) and
/// the runs of the void set row by row: one pass over blocks of rows in parallel. The void set
/// is `mask` (non-zero, already dilated) where `replace` or where there is no depth.
fn prepare<T: DepthPixel>(
    depth: &[T],
    mask: &[u8],
    width: usize,
    replace: bool,
    rows_per: usize,
    out: &mut [T],
) -> (Vec<u64>, Runs) {
    let height = depth.len() / width;
    let nw = bitrows::words(width);
    let mut holes = vec![0u64; nw * height];
    let void_blocks: Vec<BlockRuns> = out
        .par_chunks_mut(rows_per * width)
        .zip(holes.par_chunks_mut(rows_per * nw))
        .enumerate()
        .map(|(b, (ob, hb))| {
            let (mut voids, mut void_counts) = (Vec::new(), Vec::new());
            // 0/1 bytes of a row's holes and void pixels (loops that vectorise), then their bits
            let mut hole = vec![0u8; width];
            let mut void = vec![0u8; width];
            let mut void_bits = vec![0u64; nw];
            let (mut starts, mut ends) = (Positions::new(width), Positions::new(width));
            for (r, (or, hr)) in ob.chunks_mut(width).zip(hb.chunks_mut(nw)).enumerate() {
                let at = (b * rows_per + r) * width;
                let mr = if mask.is_empty() { mask } else { &mask[at..at + width] };
                let row = Row {
                    depth: &depth[at..at + width],
                    mask: mr,
                    out: or,
                    hole: &mut hole,
                    void: &mut void,
                };
                T::classify_row(row, replace);
                if !mask.is_empty() {
                    bitrows::pack_row(&void, &mut void_bits);
                    void_counts.push(bitrows::push_runs(
                        &void_bits,
                        width,
                        &mut voids,
                        &mut starts,
                        &mut ends,
                    ));
                }
                bitrows::pack_row(&hole, hr);
            }
            (voids, void_counts)
        })
        .collect();
    let mut voids = Runs::concat(void_blocks, height);
    // no mask: no runs in any row
    voids.first.resize(height + 1, 0);
    (holes, voids)
}

/// Mask (non-zero) dilated by a (2m+1)² square, as 0/1: a row sweep, then per column the count of
/// row-dilated pixels over a window of 2m+1 rows, slid down each block of rows.
fn dilate(mask: &[u8], width: usize, height: usize, m: usize, rows_per: usize) -> Vec<u8> {
    // rows: a pixel is set if a set pixel lies within m columns
    let mut h = vec![0u8; mask.len()];
    h.par_chunks_mut(width).zip(mask.par_chunks(width)).for_each(|(hr, mr)| {
        let mut last: Option<usize> = None;
        for j in 0..width {
            if mr[j] != 0 {
                last = Some(j);
            }
            if last.is_some_and(|l| j - l <= m) {
                hr[j] = 1;
            }
        }
        let mut next: Option<usize> = None;
        for j in (0..width).rev() {
            if mr[j] != 0 {
                next = Some(j);
            }
            if next.is_some_and(|l| l - j <= m) {
                hr[j] = 1;
            }
        }
    });
    // columns: a pixel is set if a row-dilated pixel lies within m rows
    let rows_per = rows_per.max(2 * m + 1);
    let mut v = vec![0u8; mask.len()];
    v.par_chunks_mut(rows_per * width).enumerate().for_each(|(b, vb)| {
        let i0 = b * rows_per;
        let row = |k: usize| &h[k * width..(k + 1) * width];
        let mut count = vec![0u32; width];
        // the window of row i0 − 1
        for k in i0.saturating_sub(m + 1)..(i0 + m).min(height) {
            for (c, &x) in count.iter_mut().zip(row(k)) {
                *c += x as u32;
            }
        }
        for (r, vr) in vb.chunks_mut(width).enumerate() {
            let i = i0 + r;
            // the window [i − m, i + m]: row i + m enters, row i − m − 1 has left
            if i + m < height {
                for (c, &x) in count.iter_mut().zip(row(i + m)) {
                    *c += x as u32;
                }
            }
            if i > m {
                for (c, &x) in count.iter_mut().zip(row(i - m - 1)) {
                    *c -= x as u32;
                }
            }
            for (a, &c) in vr.iter_mut().zip(&count) {
                *a = (c > 0) as u8;
            }
        }
    });
    v
}

/// Median-fill the hole components (`holes`, bit rows of the holes outside the void set) of at
/// most `max_px` pixels into `at` and `out`. Returns the number of pixels filled.
///
/// A hole with no hole among its 8 neighbours is a component of its own, found for whole words
/// at a time ([`bitrows::with_neighbour`]); only the holes with a hole beside them are labelled,
/// by a union–find over their runs. The medians of a pass are computed eight pixels side by side
/// ([`medians`]).
fn median_fill<T: DepthPixel>(
    at: &mut Depths<T>,
    out: &mut [T],
    holes: &[u64],
    width: usize,
    height: usize,
    max_px: usize,
) -> usize {
    let nw = at.words;
    let (joined, fill_bits) = small_holes(holes, width, height, nw, max_px);
    // the fill pixels in row-major order, and per word the number before it
    let mut px: Vec<(u32, u32)> = Vec::new();
    let mut fill_rank = Vec::with_capacity(fill_bits.len());
    let mut cols = Positions::new(width);
    for (i, row) in fill_bits.chunks(nw).enumerate() {
        cols.clear();
        for (w, &b) in row.iter().enumerate() {
            fill_rank.push(px.len() as u32 + cols.as_slice().len() as u32);
            cols.push_word(b, 64 * w as u32);
        }
        px.extend(cols.as_slice().iter().map(|&j| (i as u32, j)));
    }
    drop(joined);
    at.fill_bits = fill_bits;
    at.fill_rank = fill_rank;
    at.filled = vec![0.0; px.len()];
    // the pixels still to fill, as indices into `px`
    let mut todo: Vec<u32> = (0..px.len() as u32).collect();
    let mut filled = 0usize;
    let mut meds: Vec<f32> = Vec::new();
    let mut first_pass = true;
    while !todo.is_empty() {
        // one pass: every pixel from the depths before the pass (in parallel), then written
        meds.clear();
        meds.resize(todo.len(), 0.0);
        let a: &Depths<T> = at;
        let run = |(t, m): (&[u32], &mut [f32])| pass_medians(a, &px, t, m, height, first_pass);
        if todo.len() > 4096 {
            todo.par_chunks(MEDIAN_CHUNK).zip(meds.par_chunks_mut(MEDIAN_CHUNK)).for_each(run);
        } else {
            todo.chunks(MEDIAN_CHUNK).zip(meds.chunks_mut(MEDIAN_CHUNK)).for_each(run);
        }
        first_pass = false;
        let before = todo.len();
        let mut rest = 0;
        for x in 0..before {
            let (t, m) = (todo[x], meds[x]);
            if m > 0.0 {
                let (i, j) = px[t as usize];
                at.filled[t as usize] = m;
                out[i as usize * width + j as usize] = T::from_depth(m);
            } else {
                todo[rest] = t;
                rest += 1;
            }
        }
        if rest == before {
            break; // a component with no valid neighbour at all
        }
        filled += before - rest;
        todo.truncate(rest);
    }
    filled
}

/// Pixels whose medians are computed together: 16 kB of neighbours.
const MEDIAN_CHUNK: usize = 512;

/// The holes with a hole among their 8 neighbours, and the holes of the components of at most
/// `max_px` pixels (the lone holes and the small labelled ones), both as bit rows.
fn small_holes(holes: &[u64], width: usize, height: usize, nw: usize, max_px: usize) -> (Vec<u64>, Vec<u64>) {
    let row = |i: usize| &holes[i * nw..(i + 1) * nw];
    let mut joined = vec![0u64; holes.len()];
    for (i, o) in joined.chunks_mut(nw).enumerate() {
        let above = if i > 0 { row(i - 1) } else { &[] };
        let below = if i + 1 < height { row(i + 1) } else { &[] };
        bitrows::with_neighbour(above, row(i), below, o);
    }
    // the lone holes, then the small components of the others
    let mut fill: Vec<u64> = holes.iter().zip(&joined).map(|(&h, &j)| h & !j).collect();
    if max_px < 2 {
        return (joined, fill);
    }
    let (mut starts, mut ends) = (Positions::new(width), Positions::new(width));
    let mut spans = Vec::new();
    let mut first = Vec::with_capacity(height + 1);
    for r in joined.chunks(nw) {
        first.push(spans.len());
        bitrows::push_runs(r, width, &mut spans, &mut starts, &mut ends);
    }
    first.push(spans.len());
    let runs = Runs { first, spans };
    for (i, (s, e)) in small_components(&runs, height, max_px) {
        set_bits(&mut fill[i * nw..(i + 1) * nw], s as usize, e as usize);
    }
    (joined, fill)
}

/// Sets the bits [s, e) of a bit row.
fn set_bits(row: &mut [u64], s: usize, e: usize) {
    for (w, x) in row.iter_mut().enumerate().take(e.div_ceil(64)).skip(s / 64) {
        let (lo, hi) = ((64 * w).max(s) - 64 * w, (64 * (w + 1)).min(e) - 64 * w);
        // bits lo..hi of the word (hi − lo ≥ 1)
        *x |= (u64::MAX >> (64 - (hi - lo))) << lo;
    }
}

fn find(parent: &mut [u32], mut a: u32) -> u32 {
    while parent[a as usize] != a {
        let p = parent[parent[a as usize] as usize];
        parent[a as usize] = p;
        a = p;
    }
    a
}

/// The runs (row, (start, end)) of the 8-connected components of `runs` with at most `max_px`
/// pixels: a union–find over the runs of consecutive rows.
#[allow(clippy::needless_range_loop)] // runs and their rows' offsets indexed together
fn small_components(runs: &Runs, height: usize, max_px: usize) -> Vec<(usize, (u32, u32))> {
    let first = &runs.first;
    let runs = &runs.spans;
    let total = runs.len();
    let mut parent: Vec<u32> = (0..total as u32).collect();
    // 8-connectivity: runs of consecutive rows touch if [s−1, e] overlaps
    for i in 1..height {
        let (a1, b1) = (first[i], first[i + 1]);
        let (mut a, mut b) = (first[i - 1], first[i]);
        while a < a1 && b < b1 {
            let (sa, ea) = runs[a];
            let (sb, eb) = runs[b];
            if sa <= eb && sb <= ea {
                let (ra, rb) = (find(&mut parent, a as u32), find(&mut parent, b as u32));
                if ra != rb {
                    parent[ra.max(rb) as usize] = ra.min(rb);
                }
            }
            if ea < eb {
                a += 1;
            } else {
                b += 1;
            }
        }
    }
    let mut size = vec![0u32; total];
    for (k, &(s, e)) in runs.iter().enumerate() {
        let r = find(&mut parent, k as u32) as usize;
        size[r] += e - s;
    }
    let mut small = Vec::new();
    for i in 0..height {
        for k in first[i]..first[i + 1] {
            let r = find(&mut parent, k as u32) as usize;
            if size[r] as usize <= max_px {
                small.push((i, runs[k]));
            }
        }
    }
    small
}

/// The medians of the pixels `todo` (indices into `px`) into `meds`, from the depths of `a` (on
/// the first pass from the input alone: nothing is filled yet).
fn pass_medians<T: DepthPixel>(
    a: &Depths<T>,
    px: &[(u32, u32)],
    todo: &[u32],
    meds: &mut [f32],
    height: usize,
    first_pass: bool,
) {
    let n = todo.len().min(meds.len());
    let mut v: [Vec<f32>; 8] = std::array::from_fn(|_| vec![0f32; n]);
    for (x, &t) in todo[..n].iter().enumerate() {
        let (i, j) = px[t as usize];
        let nb = if first_pass {
            neighbours_of_input(a, i as usize, j as usize, height)
        } else {
            neighbours(a, i as usize, j as usize, height)
        };
        for (vq, y) in v.iter_mut().zip(nb) {
            vq[x] = y;
        }
    }
    medians(&v, &mut meds[..n]);
}

/// The 8 neighbours of pixel (`i`, `j`) in the input alone ([`Depths::input`]; 0 outside the
/// image): [`neighbours`] before anything is filled, without its look-ups.
#[inline]
fn neighbours_of_input<T: DepthPixel>(w: &Depths<T>, i: usize, j: usize, height: usize) -> [f32; 8] {
    let width = w.width;
    if i > 0 && j > 0 && i + 1 < height && j + 1 < width {
        let k = i * width + j;
        let (a, b) = (k - width, k + width);
        return [a - 1, a, a + 1, k - 1, k + 1, b - 1, b, b + 1].map(|k| w.input(k));
    }
    around(i, j, width, height, |ii, jj| w.input(ii * width + jj))
}

/// The 8 neighbours of pixel (`i`, `j`) (0 outside the image).
#[inline]
fn neighbours<T: DepthPixel>(w: &Depths<T>, i: usize, j: usize, height: usize) -> [f32; 8] {
    around(i, j, w.width, height, |ii, jj| w.at(ii, jj))
}

/// `f` at the 8 neighbours of (`i`, `j`) in row-major order, 0 outside the image.
#[inline]
fn around(i: usize, j: usize, width: usize, height: usize, f: impl Fn(usize, usize) -> f32) -> [f32; 8] {
    let mut v = [0f32; 8];
    let mut c = 0;
    for di in -1i64..=1 {
        for dj in -1i64..=1 {
            if (di, dj) == (0, 0) {
                continue;
            }
            let (ii, jj) = (i as i64 + di, j as i64 + dj);
            if ii >= 0 && jj >= 0 && ii < height as i64 && jj < width as i64 {
                v[c] = f(ii as usize, jj as usize);
            }
            c += 1;
        }
    }
    v
}

built_for_the_cpu! {
    /// [`medians_body`], built for the CPU.
    fn medians(v: &[Vec<f32>; 8], out: &mut [f32]) -> usize => medians_body
}

/// The median of the valid (> 0) values among the 8 neighbours `v[q][p]` of each pixel `p` (the
/// mean of the two middle ones for an even count, 0 if none) into `out[p]`, as
/// `median_of_valid` of the tests computes it for one pixel: the invalid ones become +∞, a
/// network of 19 compare–exchanges (Batcher's odd–even merge sort) sorts the eight, and the
/// middle ones are picked by selects. One loop over the pixels with no branch, so that it
/// vectorises across pixels; the same operations, so the same values. Returns the pixels with a
/// median.
#[inline(always)]
fn medians_body(v: &[Vec<f32>; 8], out: &mut [f32]) -> usize {
    let n = out.len();
    let v: [&[f32]; 8] = std::array::from_fn(|q| &v[q][..n]);
    let mut found = 0u32;
    for p in 0..n {
        let mut x: [f32; 8] = std::array::from_fn(|q| v[q][p]);
        let mut c = 0i32;
        for y in x.iter_mut() {
            let ok = *y > 0.0;
            c += ok as i32;
            *y = if ok { *y } else { f32::INFINITY };
        }
        macro_rules! cx {
            ($($a:literal $b:literal),*) => {$(
                let (s, t) = (x[$a], x[$b]);
                x[$a] = if t < s { t } else { s };
                x[$b] = if t < s { s } else { t };
            )*};
        }
        cx!(0 1, 2 3, 4 5, 6 7);
        cx!(0 2, 1 3, 4 6, 5 7);
        cx!(1 2, 5 6);
        cx!(0 4, 1 5, 2 6, 3 7);
        cx!(2 4, 3 5);
        cx!(1 2, 3 4, 5 6);
        // the middle two, at (c − 1) / 2 and c / 2 (equal for an odd count; c ≤ 8, so both ≤ 4;
        // for c = 0 the first is −1 and matches nothing: the result is 0 anyway)
        let (mut lo, mut hi) = (0f32, 0f32);
        for (q, &y) in x.iter().enumerate().take(5) {
            lo = if q as i32 == (c - 1) >> 1 { y } else { lo };
            hi = if q as i32 == c >> 1 { y } else { hi };
        }
        let even = 0.5 * (lo + hi);
        let m = if c & 1 == 1 { hi } else { even };
        let m = if c == 0 { 0.0 } else { m };
        found += (m > 0.0) as u32;
        out[p] = m;
    }
    found as usize
}

/// The median of the valid (> 0) values among `v` (the mean of the two middle ones for an even
/// count), 0 if none: the invalid ones become +∞ and all eight are sorted by a network (19
/// compare–exchanges, Batcher's odd–even merge sort), no branches. [`medians`] computes it for
/// eight pixels side by side; this one pixel at a time is its test's reference.
#[cfg(test)]
fn median_of_valid(mut v: [f32; 8]) -> f32 {
    let mut c = 0;
    for x in v.iter_mut() {
        let ok = *x > 0.0;
        c += ok as usize;
        *x = if ok { *x } else { f32::INFINITY };
    }
    sort8(&mut v);
    let even = 0.5 * (v[c.saturating_sub(1) / 2] + v[c / 2]);
    match c {
        0 => 0.0,
        _ if c % 2 == 1 => v[c / 2],
        _ => even,
    }
}

/// Sorts 8 values (no NaN) ascending with Batcher's odd–even merge network.
#[cfg(test)]
fn sort8(v: &mut [f32; 8]) {
    // compare–exchange, written out (a loop over a table of pairs would not be unrolled)
    macro_rules! cx {
        ($($a:literal $b:literal),*) => {$(
            let (x, y) = (v[$a], v[$b]);
            v[$a] = if y < x { y } else { x };
            v[$b] = if y < x { x } else { y };
        )*};
    }
    cx!(0 1, 2 3, 4 5, 6 7);
    cx!(0 2, 1 3, 4 6, 5 7);
    cx!(1 2, 5 6);
    cx!(0 4, 1 5, 2 6, 3 7);
    cx!(2 4, 3 5);
    cx!(1 2, 3 4, 5 6);
}

/// Fill every void pixel (`voids`) of `out` from the nearest valid depths of `w` up / down / left
/// / right, no farther than `lim` (Eq. 4, or inverse-distance weights for `power` > 0). Returns
/// (void pixels, filled).
#[allow(clippy::too_many_arguments)]
fn void_fill<T: DepthPixel>(
    w: &Depths<T>,
    voids: &Runs,
    width: usize,
    height: usize,
    lim: f32,
    power: f32,
    rows_per: usize,
    out: &mut [T],
) -> (usize, usize) {
    // the index of each row's first void pixel (void pixels are numbered in row-major order)
    let mut px_first = Vec::with_capacity(height + 1);
    let mut nv = 0usize;
    for i in 0..height {
        px_first.push(nv);
        nv += voids.row(i).iter().map(|&(s, e)| (e - s) as usize).sum::<usize>();
    }
    px_first.push(nv);
    let ((up_v, up_d), (down_v, down_d)) = rayon::join(
        || vertical(w, voids, &px_first, width, height, false, lim),
        || vertical(w, voids, &px_first, width, height, true, lim),
    );
    let counts: Vec<usize> = out
        .par_chunks_mut(rows_per * width)
        .enumerate()
        .map(|(b, ob)| {
            let mut filled = 0usize;
            // the right boundary (depth, column; +∞ = none) of each run of a row, last run first
            let mut rights: Vec<(f32, f32)> = Vec::new();
            let mut vals = vec![0f32; width];
            for (r, orow) in ob.chunks_mut(width).enumerate() {
                let i = b * rows_per + r;
                let runs = voids.row(i);
                if runs.is_empty() {
                    continue;
                }
                let row = |j: usize| w.at(i, j);
                // right of a run: the first valid depth before the next run, else that run's boundary
                rights.clear();
                let (mut rv, mut rc) = (0f32, f32::INFINITY);
                let mut next_start = width;
                for &(s, e) in runs.iter().rev() {
                    if let Some((j, x)) = (e as usize..next_start).map(|j| (j, row(j))).find(|p| p.1 > 0.0) {
                        (rv, rc) = (x, j as f32);
                    }
                    rights.push((rv, rc));
                    next_start = s as usize;
                }
                // left of a run: the last valid depth after the previous run, else that run's boundary
                let (mut lv, mut lc) = (0f32, f32::NEG_INFINITY);
                let mut prev_end = 0;
                let mut o = px_first[i];
                for (&(s, e), &(rv, rc)) in runs.iter().zip(rights.iter().rev()) {
                    if let Some((j, x)) =
                        (prev_end..s as usize).rev().map(|j| (j, row(j))).find(|p| p.1 > 0.0)
                    {
                        (lv, lc) = (x, j as f32);
                    }
                    prev_end = e as usize;
                    let k = o..o + (e - s) as usize;
                    let sides = Sides {
                        up: (&up_v[k.clone()], &up_d[k.clone()]),
                        down: (&down_v[k.clone()], &down_d[k.clone()]),
                        left: (lv, lc),
                        right: (rv, rc),
                    };
                    let orun = &mut orow[s as usize..e as usize];
                    filled += if power > 0.0 {
                        fill_run_idw(orun, s, &sides, lim, power)
                    } else {
                        let p = &mut vals[..orun.len()];
                        let f = eq4_run(p, s, &sides, lim);
                        T::from_depths(p, orun);
                        f
                    };
                    o = k.end;
                }
            }
            filled
        })
        .collect();
    (nv, counts.iter().sum())
}

/// The boundaries of a run of void pixels: per pixel up and down (depth, distance; 0 = none), for
/// the run left and right (depth, column; ∓∞ = none).
struct Sides<'a> {
    up: (&'a [f32], &'a [f32]),
    down: (&'a [f32], &'a [f32]),
    left: (f32, f32),
    right: (f32, f32),
}

built_for_the_cpu! {
    /// [`eq4_run_body`], built for the CPU.
    fn eq4_run(p: &mut [f32], s: u32, sd: &Sides<'_>, lim: f32) -> usize => eq4_run_body
}

/// Eq. 4 over a run starting at column `s` into `p` (0 = not filled); returns the pixels filled.
/// Branch-free (selects), so that it vectorises.
#[inline(always)]
fn eq4_run_body(p: &mut [f32], s: u32, sd: &Sides<'_>, lim: f32) -> usize {
    let ((lv, lc), (rv, rc)) = (sd.left, sd.right);
    let n = p.len();
    let (uv, ud, dv, dd) = (&sd.up.0[..n], &sd.up.1[..n], &sd.down.0[..n], &sd.down.1[..n]);
    // (a 32-bit count: as many lanes a vector as the f32 values)
    let mut filled = 0u32;
    for x in 0..n {
        let c = (s as i32 + x as i32) as f32;
        let (dl, dr) = (c - lc, rc - c);
        let (pl, dl) = if dl <= lim { (lv, dl) } else { (0.0, 0.0) };
        let (pr, dr) = if dr <= lim { (rv, dr) } else { (0.0, 0.0) };
        let (v, sv) = pair(uv[x], ud[x], dv[x], dd[x]);
        let (h, sh) = pair(pl, dl, pr, dr);
        // Eq. 4: each axis weighted by the other's span; an axis with no side has value 0
        let mix = (sh * v + sv * h) / (sh + sv);
        let q = if (sh > 0.0) & (sv > 0.0) {
            mix
        } else if sh > 0.0 {
            h
        } else {
            v
        };
        filled += (q > 0.0) as u32;
        p[x] = q;
    }
    filled as usize
}

/// A pair of opposite sides (depth, distance; distance 0 = none, then depth 0) as (value, span):
/// the linear interpolation between them, or the side there is as if mirrored (span 2·d), or
/// (0, 0). Branch-free.
#[inline]
fn pair(a: f32, da: f32, b: f32, db: f32) -> (f32, f32) {
    let both = (da > 0.0) & (db > 0.0);
    let mix = (db * a + da * b) / (da + db);
    let one = if da > 0.0 { a } else { b };
    if both {
        (mix, da + db)
    } else {
        (one, 2.0 * (da + db))
    }
}

/// Inverse-distance weights d^−power over a run starting at column `s`; returns the pixels filled.
fn fill_run_idw<T: DepthPixel>(out: &mut [T], s: u32, sd: &Sides, lim: f32, power: f32) -> usize {
    let ((lv, lc), (rv, rc)) = (sd.left, sd.right);
    let mut filled = 0;
    let vert = sd.up.0.iter().zip(sd.up.1).zip(sd.down.0.iter().zip(sd.down.1));
    for ((o, c), ((&uv, &ud), (&dv, &dd))) in out.iter_mut().zip(s..).zip(vert) {
        let c = c as f32;
        let (dl, dr) = (c - lc, rc - c);
        let (mut num, mut den) = (0f32, 0f32);
        for (v, d) in [
            (uv, ud),
            (dv, dd),
            (lv, if dl <= lim { dl } else { 0.0 }),
            (rv, if dr <= lim { dr } else { 0.0 }),
        ] {
            if d > 0.0 {
                let w = d.powf(-power);
                num += w * v;
                den += w;
            }
        }
        let p = if den > 0.0 { num / den } else { 0.0 };
        filled += (p > 0.0) as usize;
        *o = T::from_depth(p);
    }
    filled
}

/// The up (`down` false) or down boundary of every void pixel, as (depths, distances), distance 0
/// = none (the border, or farther than `lim`): one sweep over the rows in that direction, keeping
/// per column the boundary of its current stretch of void pixels.
fn vertical<T: DepthPixel>(
    w: &Depths<T>,
    voids: &Runs,
    px_first: &[usize],
    width: usize,
    height: usize,
    down: bool,
    lim: f32,
) -> (Vec<f32>, Vec<f32>) {
    let nv = px_first[height];
    let mut val = vec![0f32; nv];
    let mut dist = vec![0f32; nv];
    // per column: the boundary depth and its row (+∞ = none) of the last void pixel seen, and
    // that pixel's row (usize::MAX = none yet)
    let mut col_v = vec![0f32; width];
    let mut col_r = vec![f32::INFINITY; width];
    let mut last_void = vec![usize::MAX; width];
    // the row before `i` in the sweep's order (None at the border)
    let before = |i: usize| if down { (i + 1 < height).then_some(i + 1) } else { i.checked_sub(1) };
    for step in 0..height {
        let i = if down { height - 1 - step } else { step };
        let runs = voids.row(i);
        if runs.is_empty() {
            continue;
        }
        let prev = before(i);
        let prev_runs = prev.map_or(&[][..], |p| voids.row(p));
        // where the pixel before is not void: search through the holes for a valid depth, the
        // column's last void pixel (its boundary holds) or the border (none)
        for_each_uncovered(runs, prev_runs, |j| {
            let mut k = prev;
            while let Some(kk) = k {
                let x = w.at(kk, j);
                if x > 0.0 {
                    (col_v[j], col_r[j]) = (x, kk as f32);
                    return;
                }
                if kk == last_void[j] {
                    return;
                }
                k = before(kk);
            }
            col_r[j] = f32::INFINITY;
        });
        let fi = i as f32;
        let mut o = px_first[i];
        for &(s, e) in runs {
            let (s, e) = (s as usize, e as usize);
            let k = o..o + (e - s);
            let dst = val[k.clone()].iter_mut().zip(&mut dist[k.clone()]);
            let src = col_v[s..e].iter().zip(&col_r[s..e]);
            for ((v, d), (&cv, &cr)) in dst.zip(src) {
                let dd = (fi - cr).abs();
                (*v, *d) = if dd <= lim { (cv, dd) } else { (0.0, 0.0) };
            }
            last_void[s..e].fill(i);
            o = k.end;
        }
    }
    (val, dist)
}

/// Calls `f(j)` for every column `j` of `runs` that no run of `other` covers (both sorted).
fn for_each_uncovered(runs: &[(u32, u32)], other: &[(u32, u32)], mut f: impl FnMut(usize)) {
    let mut p = 0;
    for &(s, e) in runs {
        let mut j = s;
        while j < e {
            while p < other.len() && other[p].1 <= j {
                p += 1;
            }
            // uncovered up to the next covering run (or the end), then covered to its end
            let (cs, ce) = other.get(p).map_or((e, e), |&(a, b)| (a.max(j).min(e), b.min(e)));
            for c in j..cs {
                f(c as usize);
            }
            j = ce.max(cs);
        }
    }
}
#[cfg(test)]
#[path = "repair_tests.rs"]
mod tests;
