//! Native kernel of mocapflow: the SQUAD quaternion lifting scheme.
//!
//! Same conventions as `src/mocapflow/lifting.py` (the readable numpy reference)
//! and `../shared/docs/lifting.md`: unit quaternions `[w, x, y, z]`, scalar first;
//! hemisphere continuity of the input first; split into evens and odds; predict
//! each odd by `squad(e_k, e_{k+1}, s_k, s_{k+1}, ½)` over geodesically extended
//! evens; detail `d_k = o_k p_k⁻¹` with `w ≥ 0`; update `e'_k = d_k^{½} e_k`
//! ("paper") or `d_k^{¼} d_{k-1}^{¼} e_k` ("symmetric").
//!
//! Why by hand: no library computes a lifting scheme on quaternions; PyWavelets and
//! its peers are real-valued.
//!
//! Layout. The Python side hands over C-contiguous float64 arrays `(B, N, 4)`. A
//! decomposition of `L` steps is *packed* per signal into `N` quaternions:
//! `[coarse (n_L) | details of step L-1 | … | details of step 0 (the finest)]` with
//! `n_0 = N`, `n_{i+1} = ⌈n_i / 2⌉`: the details of step `i` occupy `[n_{i+1}, n_i)`.
//!
//! Modules: [`algebra`] (quaternions at `t = ½`, the `log`/`exp` series),
//! [`block`] (the vectorised loops of one block of a step), [`window`] (a step's
//! streaming input), [`continuity`] (hemisphere continuity and the unit check on the
//! fly), [`analysis`] and [`synthesis`] (the forward and inverse transform of one
//! signal, all steps at once, in cache), [`prefetch`] (hints for the long arrays),
//! [`interpolation`] (`slerp`/`squad` at any `t` and control points, for channels),
//! [`text`] (the numbers of a text file's data block, for the BVH reader), [`spline`] (the banded
//! solves and traces of the GCV smoothing spline); this file holds the batch driver and the Python
//! functions.
//!
//! Cost (the "note on cost" of lifting.md). At `t = ½` every slerp is a normalised
//! sum and `d^{½} = (1 + d)/|1 + d|`: no trigonometry. Only control points need
//! `log`/`exp`, each pair of neighbouring evens one `log`, each control point one `exp`.
//! The kernel is compiled three times, for the baseline x86-64, AVX2 and AVX-512; the
//! best the CPU has is used (`MOCAPFLOW_SIMD=sse2|avx2|avx512` caps it). Without FMA
//! contraction all three give the same bits.
//!
//! Threads: `threads = 0` uses all cores (rayon's global pool), `1` the calling thread
//! only, `n` that many; the calling thread and the pool's workers take the signals one
//! at a time. The GIL is released while the kernel runs. The kernel checks that every
//! input quaternion is unit (to `tol`, as `mocapflow.quaternion.check_unit` does) while
//! it reads it, and returns `None` if one is not; the Python side then names the
//! offending sample.

#![allow(clippy::needless_range_loop)] // the block loops index several arrays in step

mod algebra;
mod analysis;
mod block;
mod continuity;
mod interpolation;
mod prefetch;
mod spline;
mod synthesis;
mod text;
mod window;

use algebra::*;
use block::{Work, BLOCK};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use window::Window;

/// Input samples a step's window holds beyond what it keeps between rounds.
const CHUNK: usize = 2048;

/// Input samples fed per round (at most): the reading comes in small bursts, and the
/// next one is prefetched while a round computes.
const FEED: usize = 256;

thread_local! {
    /// Each thread's memory for the kernel, kept from call to call.
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::new(CHUNK));
}

/// Per-thread memory: the block buffers and one window per step (about 22 kB and
/// `75 kB × steps`, of which only the part in use is touched).
pub struct Scratch {
    work: Box<Work>,
    windows: Vec<Window>,
    chunk: usize,
}

impl Scratch {
    fn new(chunk: usize) -> Self {
        assert!(chunk >= 4 * BLOCK, "windows must hold several blocks");
        Scratch { work: Work::new(), windows: Vec::new(), chunk }
    }

    /// The block buffers and `levels` empty windows.
    fn prepare(&mut self, levels: usize) -> (&mut Work, &mut [Window]) {
        while self.windows.len() < levels {
            self.windows.push(Window::new(self.chunk + 2 * BLOCK + 8));
        }
        for w in &mut self.windows[..levels] {
            w.clear();
        }
        (&mut self.work, &mut self.windows[..levels])
    }
}

/// `out = input` made hemisphere-continuous (no steps); whether every sample is unit.
#[inline(always)]
fn continuous_copy(input: &[Q], out: &mut [Q], tol: f64) -> bool {
    continuity::Continuity::new().apply(input, out);
    continuity::all_unit(input, tol)
}

/// Lengths `n_0 = N, n_1 … n_L` of the coarse signal after each step.
fn lengths(n: usize, levels: usize) -> Vec<usize> {
    let mut out = vec![n];
    for _ in 0..levels {
        out.push(out.last().unwrap().div_ceil(2));
    }
    out
}

fn max_steps(mut n: usize) -> usize {
    let mut steps = 0;
    while n > 1 {
        n = n.div_ceil(2);
        steps += 1;
    }
    steps
}

#[inline(always)]
fn forward_body(input: &[Q], out: &mut [Q], lens: &[usize], symmetric: bool, tol: f64, s: &mut Scratch) -> bool {
    if lens.len() == 1 {
        return continuous_copy(input, out, tol);
    }
    analysis::forward_signal(input, out, lens, symmetric, tol, s)
}

#[inline(always)]
fn inverse_body(packed: &[Q], out: &mut [Q], lens: &[usize], symmetric: bool, tol: f64, s: &mut Scratch) -> bool {
    if lens.len() == 1 {
        return continuous_copy(packed, out, tol);
    }
    synthesis::inverse_signal(packed, out, lens, symmetric, tol, s)
}

/// The instruction sets the kernel is built for.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Debug)]
enum Simd {
    Sse2,
    Avx2,
    Avx512,
}

/// The best build the CPU runs, capped by `MOCAPFLOW_SIMD`.
fn simd() -> Simd {
    static CHOICE: OnceLock<Simd> = OnceLock::new();
    *CHOICE.get_or_init(|| {
        #[allow(unused_mut)]
        let mut best = Simd::Sse2;
        #[cfg(target_arch = "x86_64")]
        {
            if is_x86_feature_detected!("avx2") {
                best = Simd::Avx2;
            }
            if is_x86_feature_detected!("avx512f")
                && is_x86_feature_detected!("avx512dq")
                && is_x86_feature_detected!("avx512vl")
            {
                best = Simd::Avx512;
            }
        }
        let cap = match std::env::var("MOCAPFLOW_SIMD").as_deref() {
            Ok("sse2") => Simd::Sse2,
            Ok("avx2") => Simd::Avx2,
            _ => Simd::Avx512,
        };
        best.min(cap)
    })
}

/// A function compiled for each instruction set, the best one chosen at run time.
macro_rules! dispatched {
    ($(#[$m:meta])* fn $name:ident($($arg:ident: $ty:ty),*) -> $ret:ty = $body:path;) => {
        $(#[$m])*
        fn $name($($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                unsafe fn avx2($($arg: $ty),*) -> $ret {
                    $body($($arg),*)
                }
                #[target_feature(enable = "avx2,avx512f,avx512dq,avx512vl")]
                unsafe fn avx512($($arg: $ty),*) -> $ret {
                    $body($($arg),*)
                }
                match simd() {
                    // SAFETY: the CPU has these instructions (checked at run time by `simd`).
                    Simd::Avx512 => return unsafe { avx512($($arg),*) },
                    Simd::Avx2 => return unsafe { avx2($($arg),*) },
                    Simd::Sse2 => {}
                }
            }
            $body($($arg),*)
        }
    };
}

dispatched! {
    fn forward_signal(input: &[Q], out: &mut [Q], lens: &[usize], symmetric: bool, tol: f64, s: &mut Scratch) -> bool = forward_body;
}
dispatched! {
    fn inverse_signal(input: &[Q], out: &mut [Q], lens: &[usize], symmetric: bool, tol: f64, s: &mut Scratch) -> bool = inverse_body;
}
dispatched! {
    /// Control points of one signal; whether every sample is unit.
    fn control_signal(input: &[Q], out: &mut [Q], tol: f64, s: &mut Scratch) -> bool = control_body;
}

dispatched! {
    /// `slerp`/`squad` between samples; whether every quaternion used is unit.
    fn interpolate_samples(v: &[Q], c: Option<&[Q]>, index: &[usize], t: &[f64], out: &mut [Q], tol: f64, w: &mut interpolation::Queries) -> bool = interpolation::interpolate;
}

/// The checked `i64` indices as `usize` (same size and alignment on 64-bit targets).
fn as_indices(index: &[i64]) -> &[usize] {
    const { assert!(std::mem::size_of::<usize>() == std::mem::size_of::<i64>()) };
    // SAFETY: every index was checked to be ≥ 0, and usize has the layout of i64 here.
    unsafe { std::slice::from_raw_parts(index.as_ptr() as *const usize, index.len()) }
}

#[inline(always)]
fn control_body(input: &[Q], out: &mut [Q], tol: f64, s: &mut Scratch) -> bool {
    interpolation::control_points(input, out, &mut s.work);
    continuity::all_unit(input, tol)
}

// ---------------------------------------------------------------- batch driver
fn as_quats(s: &[f64]) -> &[Q] {
    // SAFETY: [f64; 4] has the alignment of f64 and no padding; len is a multiple of 4.
    unsafe { std::slice::from_raw_parts(s.as_ptr() as *const Q, s.len() / 4) }
}

fn as_quats_mut(s: &mut [f64]) -> &mut [Q] {
    // SAFETY: as in `as_quats`.
    unsafe { std::slice::from_raw_parts_mut(s.as_mut_ptr() as *mut Q, s.len() / 4) }
}

/// Run `f(signal_in, signal_out, scratch)` over the batch (signals of `n` samples) on
/// `threads` threads (0: one per core): the calling thread and `threads - 1` workers of a
/// rayon pool (the global one for `threads = 0`) take the signals one at a time, so the
/// caller starts at once, while the workers wake up. Returns whether `f` returned
/// `true` for every signal (all stop at the first `false`).
fn run_batch<F>(input: &[Q], out: &mut [Q], n: usize, threads: usize, f: F) -> Result<bool, String>
where
    F: Fn(&[Q], &mut [Q], &mut Scratch) -> bool + Sync + Send,
{
    if n == 0 {
        return Ok(true);
    }
    let b = input.len() / n;
    let workers = if threads == 0 { rayon::current_num_threads() } else { threads }.min(b).max(1);
    let jobs = Mutex::new(input.chunks_exact(n).zip(out.chunks_exact_mut(n)));
    let unit = AtomicBool::new(true);
    let work = || {
        SCRATCH.with_borrow_mut(|scratch| {
            while unit.load(Ordering::Relaxed) {
                let Some((i, o)) = jobs.lock().unwrap_or_else(|e| e.into_inner()).next() else { break };
                if !f(i, o, scratch) {
                    unit.store(false, Ordering::Relaxed);
                }
            }
        })
    };
    on_workers(workers, threads, &work)?;
    Ok(unit.load(Ordering::Relaxed))
}

/// Run `f(index, chunk)` for each `chunk`-long piece of `out` on `threads` threads, as [`run_batch`]
/// shares its signals.
fn run_chunks<F>(out: &mut [f64], chunk: usize, threads: usize, f: F) -> Result<(), String>
where
    F: Fn(usize, &mut [f64]) + Sync + Send,
{
    let count = out.len() / chunk.max(1);
    if count == 0 {
        return Ok(());
    }
    let workers = if threads == 0 { rayon::current_num_threads() } else { threads }.min(count).max(1);
    let jobs = Mutex::new(out.chunks_mut(chunk).enumerate());
    let work = || loop {
        let Some((i, o)) = jobs.lock().unwrap_or_else(|e| e.into_inner()).next() else { break };
        f(i, o);
    };
    on_workers(workers, threads, &work)
}

/// Run `work` on the calling thread and `workers - 1` more: rayon's global pool's for `threads = 0`,
/// else a pool of that size; `work` takes its jobs from a shared queue until it is empty.
fn on_workers(workers: usize, threads: usize, work: &(dyn Fn() + Sync)) -> Result<(), String> {
    if workers == 1 {
        work();
    } else if threads == 0 {
        rayon::in_place_scope(|scope| {
            (1..workers).for_each(|_| scope.spawn(move |_| work()));
            work();
        });
    } else {
        pool(workers - 1)?.in_place_scope(|scope| {
            (1..workers).for_each(|_| scope.spawn(move |_| work()));
            work();
        });
    }
    Ok(())
}

/// A pool of `size` rayon workers, built once per size.
fn pool(size: usize) -> Result<Arc<rayon::ThreadPool>, String> {
    type Pools = Mutex<Vec<(usize, Arc<rayon::ThreadPool>)>>;
    static POOLS: OnceLock<Pools> = OnceLock::new();
    let mut pools = POOLS.get_or_init(Default::default).lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, p)) = pools.iter().find(|(s, _)| *s == size) {
        return Ok(p.clone());
    }
    let p = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(size).build().map_err(|e| e.to_string())?);
    pools.push((size, p.clone()));
    Ok(p)
}

/// Shape `(B, N)` of a `(B, N, 4)` array, and `levels` checked against `N`.
fn check_args(shape: &[usize], name: &str, levels: usize) -> PyResult<(usize, usize)> {
    if shape.len() != 3 || shape[2] != 4 {
        return Err(PyValueError::new_err(format!("{name} must have shape (B, N, 4), got {shape:?}")));
    }
    let n = shape[1];
    if levels > max_steps(n) {
        return Err(PyValueError::new_err(format!("levels must be at most {} for {n} samples", max_steps(n))));
    }
    Ok((shape[0], n))
}

type Signal = fn(&[Q], &mut [Q], &[usize], bool, f64, &mut Scratch) -> bool;

/// The body of [`forward`] and [`inverse`].
#[allow(clippy::too_many_arguments)]
fn transform<'py>(
    py: Python<'py>,
    x: PyReadonlyArray3<'py, f64>,
    name: &str,
    levels: usize,
    symmetric: bool,
    threads: usize,
    tol: f64,
    signal: Signal,
) -> PyResult<Option<Bound<'py, PyArray3<f64>>>> {
    let (b, n) = check_args(x.shape(), name, levels)?;
    let input = x.as_slice().map_err(|_| PyValueError::new_err(format!("{name} must be C-contiguous")))?;
    let lens = lengths(n, levels);
    // SAFETY: a new C-contiguous array that nothing else sees; the kernel writes every
    // element before anything reads it (f64 has no invalid bit patterns).
    let out_array = unsafe { PyArray3::<f64>::new(py, [b, n, 4], false) };
    let out = unsafe { out_array.as_slice_mut() }.map_err(|e| PyValueError::new_err(e.to_string()))?;
    let unit = py
        .detach(|| {
            run_batch(as_quats(input), as_quats_mut(out), n, threads, |i, o, s| signal(i, o, &lens, symmetric, tol, s))
        })
        .map_err(PyValueError::new_err)?;
    Ok(unit.then_some(out_array))
}

/// Forward transform of a C-contiguous `(B, N, 4)` float64 array of unit quaternions,
/// `levels` steps. Returns the packed decomposition `(B, N, 4)`: `[coarse | details of
/// the deepest step | … | finest details]`, or `None` if some input quaternion's norm
/// is off 1 by more than `tol` (or NaN; the default `tol = inf` checks for NaN only).
/// `threads`: 0 = all cores (rayon's pool), 1 = the calling thread only, n = n workers.
#[pyfunction]
#[pyo3(signature = (q, levels, symmetric = false, threads = 0, tol = f64::INFINITY))]
fn forward<'py>(
    py: Python<'py>,
    q: PyReadonlyArray3<'py, f64>,
    levels: usize,
    symmetric: bool,
    threads: usize,
    tol: f64,
) -> PyResult<Option<Bound<'py, PyArray3<f64>>>> {
    transform(py, q, "q", levels, symmetric, threads, tol, forward_signal)
}

/// Inverse of [`forward`]: from a packed `(B, N, 4)` decomposition of `levels` steps
/// to the hemisphere-continuous signal `(B, N, 4)`, or `None` if some quaternion of the
/// decomposition is not unit (to `tol`). Details are taken with `w ≥ 0`.
#[pyfunction]
#[pyo3(signature = (packed, levels, symmetric = false, threads = 0, tol = f64::INFINITY))]
fn inverse<'py>(
    py: Python<'py>,
    packed: PyReadonlyArray3<'py, f64>,
    levels: usize,
    symmetric: bool,
    threads: usize,
    tol: f64,
) -> PyResult<Option<Bound<'py, PyArray3<f64>>>> {
    transform(py, packed, "packed", levels, symmetric, threads, tol, inverse_signal)
}

/// Squad control points of each signal of a C-contiguous `(B, N, 4)` float64 array of unit
/// quaternions, as `mocapflow.quaternion.control_points`; `None` if some quaternion is
/// not unit (to `tol`). `threads` as in [`forward`].
#[pyfunction]
#[pyo3(signature = (q, threads = 0, tol = f64::INFINITY))]
fn control_points<'py>(
    py: Python<'py>,
    q: PyReadonlyArray3<'py, f64>,
    threads: usize,
    tol: f64,
) -> PyResult<Option<Bound<'py, PyArray3<f64>>>> {
    let (b, n) = check_args(q.shape(), "q", 0)?;
    let input = q.as_slice().map_err(|_| PyValueError::new_err("q must be C-contiguous"))?;
    // SAFETY: as in `transform`: every element is written before anything reads it.
    let out_array = unsafe { PyArray3::<f64>::new(py, [b, n, 4], false) };
    let out = unsafe { out_array.as_slice_mut() }.map_err(|e| PyValueError::new_err(e.to_string()))?;
    let unit = py
        .detach(|| run_batch(as_quats(input), as_quats_mut(out), n, threads, |i, o, s| control_signal(i, o, tol, s)))
        .map_err(PyValueError::new_err)?;
    Ok(unit.then_some(out_array))
}

/// `slerp(values[i], values[i+1], t)` for each `(i, t)` of `index` and `t` (`(M,)`), or
/// with `controls` (the signal's control points, `(N, 4)`) `squad(values[i],
/// values[i+1], controls[i], controls[i+1], t)`: a `(M, 4)` array, or `None` if a
/// quaternion used is not unit (to `tol`). Every `i` must be in `0 ..= N - 2`.
#[pyfunction]
#[pyo3(signature = (values, index, t, controls = None, tol = f64::INFINITY))]
fn interpolate<'py>(
    py: Python<'py>,
    values: PyReadonlyArray2<'py, f64>,
    index: PyReadonlyArray1<'py, i64>,
    t: PyReadonlyArray1<'py, f64>,
    controls: Option<PyReadonlyArray2<'py, f64>>,
    tol: f64,
) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
    let n = values.shape()[0];
    if values.shape()[1] != 4 || controls.as_ref().is_some_and(|c| c.shape() != values.shape()) {
        return Err(PyValueError::new_err("values (and controls) must have shape (N, 4)"));
    }
    let contiguous = |e| PyValueError::new_err(format!("{e}: arrays must be C-contiguous"));
    let v = as_quats(values.as_slice().map_err(contiguous)?);
    let c = controls.as_ref().map(|c| c.as_slice().map(as_quats)).transpose().map_err(contiguous)?;
    let (index, t) = (index.as_slice().map_err(contiguous)?, t.as_slice().map_err(contiguous)?);
    if index.len() != t.len() {
        return Err(PyValueError::new_err("index and t must have the same length"));
    }
    if let Some(bad) = index.iter().find(|&&i| i < 0 || i as usize + 1 >= n) {
        return Err(PyValueError::new_err(format!("index {bad} is outside 0..={} for {n} samples", n as i64 - 2)));
    }
    // SAFETY: as in `transform`: every element is written before anything reads it.
    let out_array = unsafe { PyArray2::<f64>::new(py, [index.len(), 4], false) };
    let out = as_quats_mut(unsafe { out_array.as_slice_mut() }.map_err(|e| PyValueError::new_err(e.to_string()))?);
    let index: &[usize] = as_indices(index);
    let unit = py.detach(|| interpolate_samples(v, c, index, t, out, tol, &mut interpolation::Queries::new()));
    Ok(unit.then_some(out_array))
}

/// The whitespace-separated numbers of `text` as a 1-D float64 array, parsed without the GIL; `None` at the
/// first token that is not a number (the caller falls back to its own tokenizer).
#[pyfunction]
fn parse_numbers<'py>(py: Python<'py>, text: &str) -> Option<Bound<'py, PyArray1<f64>>> {
    let mut out = Vec::with_capacity(text.len() / 8);
    let whole = py.detach(|| text::parse_numbers(text, &mut out));
    whole.then(|| out.into_pyarray(py))
}

/// What [`spline_args`] gives: factors `P`, unknowns `m`, the factors, and the columns `K` and values of `dy`.
type SplineArgs<'a> = (usize, usize, &'a [f64], Option<(usize, &'a [f64])>);

/// The banded factors `(P, 3, m)` and second differences `(m, K)` of a GCV spline, checked.
fn spline_args<'a>(
    chol: &'a PyReadonlyArray3<'_, f64>,
    dy: Option<&'a PyReadonlyArray2<'_, f64>>,
) -> PyResult<SplineArgs<'a>> {
    let shape = chol.shape();
    if shape.len() != 3 || shape[1] != 3 || shape[2] < 3 {
        return Err(PyValueError::new_err(format!("chol must have shape (P, 3, m >= 3), got {shape:?}")));
    }
    let contiguous = |_| PyValueError::new_err("arrays must be C-contiguous");
    let c = chol.as_slice().map_err(contiguous)?;
    let d = match dy {
        None => None,
        Some(dy) => {
            if dy.shape()[0] != shape[2] {
                return Err(PyValueError::new_err(format!("dy must have {} rows, got {:?}", shape[2], dy.shape())));
            }
            Some((dy.shape()[1], dy.as_slice().map_err(contiguous)?))
        }
    };
    Ok((shape[0], shape[2], c, d))
}

/// `‖Dᵀ g‖²` of every column of `dy` (`(m, K)`, the second differences of the samples) for each
/// factor of `chol` (`(P, 3, m)`, LAPACK's lower band storage of `M = T + α D Dᵀ`), `M g = D y`:
/// a `(P, K)` array (`mocapflow.analysis.spline`). `threads` as in [`forward`].
#[pyfunction]
#[pyo3(signature = (chol, dy, threads = 0))]
fn spline_residuals<'py>(
    py: Python<'py>,
    chol: PyReadonlyArray3<'py, f64>,
    dy: PyReadonlyArray2<'py, f64>,
    threads: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (p, m, c, d) = spline_args(&chol, Some(&dy))?;
    let (k, d) = d.expect("dy given");
    let mut out = vec![0.0; p * k];
    let cols: Vec<usize> = (0..k).collect();
    py.detach(|| {
        run_chunks(&mut out, k, threads, |j, o| {
            let mut g = vec![0.0; m * k];
            spline::residual(&c[j * 3 * m..(j + 1) * 3 * m], d, k, &cols, &mut g, o);
        })
    })
    .map_err(PyValueError::new_err)?;
    Ok(numpy::ndarray::Array2::from_shape_vec((p, k), out).expect("shape").into_pyarray(py))
}

/// `‖Dᵀ g‖²` of column `j` of `dy` (`(m, K)`) with factor `j` of `chol` (`(K, 3, m)`): a `(K,)` array.
#[pyfunction]
#[pyo3(signature = (chol, dy, threads = 0))]
fn spline_residuals_each<'py>(
    py: Python<'py>,
    chol: PyReadonlyArray3<'py, f64>,
    dy: PyReadonlyArray2<'py, f64>,
    threads: usize,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (p, m, c, d) = spline_args(&chol, Some(&dy))?;
    let (k, d) = d.expect("dy given");
    if p != k {
        return Err(PyValueError::new_err(format!("one factor a column: {p} factors for {k} columns")));
    }
    let mut out = vec![0.0; k];
    py.detach(|| {
        run_chunks(&mut out, 1, threads, |j, o| {
            let mut g = vec![0.0; m];
            spline::residual(&c[j * 3 * m..(j + 1) * 3 * m], d, k, &[j], &mut g, o);
        })
    })
    .map_err(PyValueError::new_err)?;
    Ok(out.into_pyarray(py))
}

/// `tr(M⁻¹ D Dᵀ)` for each factor of `chol` (`(P, 3, m)`): a `(P,)` array.
#[pyfunction]
#[pyo3(signature = (chol, threads = 0))]
fn spline_traces<'py>(
    py: Python<'py>,
    chol: PyReadonlyArray3<'py, f64>,
    threads: usize,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (p, m, c, _) = spline_args(&chol, None)?;
    let mut out = vec![0.0; p];
    py.detach(|| run_chunks(&mut out, 1, threads, |j, o| o[0] = spline::trace(&c[j * 3 * m..(j + 1) * 3 * m])))
        .map_err(PyValueError::new_err)?;
    Ok(out.into_pyarray(py))
}

/// Number of workers in rayon's global pool (what `threads=0` uses).
#[pyfunction]
fn max_threads() -> usize {
    rayon::current_num_threads()
}

/// The instruction set the kernel runs with: `"avx512"`, `"avx2"` or `"sse2"`.
#[pyfunction]
fn simd_level() -> &'static str {
    match simd() {
        Simd::Avx512 => "avx512",
        Simd::Avx2 => "avx2",
        Simd::Sse2 => "sse2",
    }
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(forward, m)?)?;
    m.add_function(wrap_pyfunction!(inverse, m)?)?;
    m.add_function(wrap_pyfunction!(control_points, m)?)?;
    m.add_function(wrap_pyfunction!(interpolate, m)?)?;
    m.add_function(wrap_pyfunction!(parse_numbers, m)?)?;
    m.add_function(wrap_pyfunction!(max_threads, m)?)?;
    m.add_function(wrap_pyfunction!(simd_level, m)?)?;
    m.add_function(wrap_pyfunction!(spline_residuals, m)?)?;
    m.add_function(wrap_pyfunction!(spline_residuals_each, m)?)?;
    m.add_function(wrap_pyfunction!(spline_traces, m)?)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    pub fn rand_unit(seed: &mut u64) -> Q {
        let mut next = || {
            *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((*seed >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
        };
        normalize([next(), next(), next(), next()])
    }

    /// A smooth rotation signal (small steps: the series paths) with occasional jumps
    /// (the wide `log`) and sign flips (hemisphere continuity).
    fn signal(n: usize, seed: &mut u64) -> Vec<Q> {
        let axis = rand_unit(seed);
        let mut out = Vec::with_capacity(n);
        let mut q = rand_unit(seed);
        for i in 0..n {
            let jump = if i % 97 == 13 { 1.5 } else { 0.02 };
            let r = normalize([1.0, jump * axis[1], jump * axis[2], jump * axis[3]]);
            q = normalize(mul(q, r));
            out.push(if i % 5 == 0 { neg(q) } else { q });
        }
        out
    }

    fn angle_between(a: Q, b: Q) -> f64 {
        let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3]];
        let s = [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]];
        4.0 * dot(d, d).sqrt().atan2(dot(s, s).sqrt()).min(dot(s, s).sqrt().atan2(dot(d, d).sqrt()))
    }

    fn run(f: Signal, x: &[Q], lens: &[usize], symmetric: bool, chunk: usize) -> (Vec<Q>, bool) {
        let mut out = vec![IDENTITY; x.len()];
        let ok = f(x, &mut out, lens, symmetric, 1e-6, &mut Scratch::new(chunk));
        (out, ok)
    }

    /// Every split into rounds gives the same bits, and the round trip is exact.
    #[test]
    fn round_trip_any_chunk() {
        let mut seed = 7u64;
        for symmetric in [false, true] {
            for n in (1..300usize).chain([511, 512, 513, 1000, 1023, 1025, 2047, 2049, 4097, 9000]) {
                let x: Vec<Q> =
                    if n % 2 == 0 { signal(n, &mut seed) } else { (0..n).map(|_| rand_unit(&mut seed)).collect() };
                let mut cont = vec![IDENTITY; n];
                assert!(continuous_copy(&x, &mut cont, 1e-6));
                let deepest = max_steps(n);
                for levels in [0, 1, 2, deepest.saturating_sub(1), deepest] {
                    if levels > deepest {
                        continue;
                    }
                    let lens = lengths(n, levels);
                    let (packed, ok) = run(forward_signal, &x, &lens, symmetric, CHUNK);
                    assert!(ok);
                    for chunk in [4 * BLOCK, 1000] {
                        assert_eq!(run(forward_signal, &x, &lens, symmetric, chunk).0, packed, "n={n} chunk={chunk}");
                    }
                    let (back, ok) = run(inverse_signal, &packed, &lens, symmetric, CHUNK);
                    assert!(ok);
                    for chunk in [4 * BLOCK, 1000] {
                        assert_eq!(
                            run(inverse_signal, &packed, &lens, symmetric, chunk).0,
                            back,
                            "n={n} chunk={chunk}"
                        );
                    }
                    for i in 0..n {
                        assert!(angle_between(back[i], cont[i]) < 1e-12, "n={n} levels={levels} i={i}");
                        assert!(dot(back[i], cont[i]) > 0.0, "continuity n={n} i={i}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_sample_off_the_unit_sphere_is_reported() {
        let mut seed = 9u64;
        let n = 3000;
        let lens = lengths(n, max_steps(n));
        for at in [0, 1, 1500, n - 1] {
            let mut x = signal(n, &mut seed);
            x[at] = scale(x[at], 1.001);
            assert!(!run(forward_signal, &x, &lens, false, CHUNK).1);
            x[at] = [f64::NAN; 4];
            assert!(!run(forward_signal, &x, &lens, false, CHUNK).1);
            let (mut packed, ok) = run(forward_signal, &signal(n, &mut seed), &lens, true, CHUNK);
            assert!(ok);
            packed[at] = scale(packed[at], 0.999);
            assert!(!run(inverse_signal, &packed, &lens, true, CHUNK).1);
        }
    }
}
