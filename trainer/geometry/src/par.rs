//! The one place that knows whether this crate runs in parallel: with the `parallel` feature
//! (default) these helpers use rayon and faer's rayon backend; without it (the `wasm32` build,
//! which has no threads) they are plain sequential loops. Results are the same either way: every
//! parallel map collects in input order, and every reduction that depends on the split is split
//! by the thread count the caller asks for, not by the pool.

use faer::{MatMut, Par};

/// faer's parallelism for `threads` threads: rayon with that many workers, or sequential for one
/// thread (and always without the `parallel` feature).
pub(crate) fn faer_par(threads: usize) -> Par {
    #[cfg(feature = "parallel")]
    if threads > 1 {
        return Par::rayon(threads);
    }
    let _ = threads;
    Par::Seq
}

/// Runs `a` and `b`, side by side where threads are available.
pub(crate) fn join<RA: Send, RB: Send>(
    a: impl FnOnce() -> RA + Send,
    b: impl FnOnce() -> RB + Send,
) -> (RA, RB) {
    #[cfg(feature = "parallel")]
    return rayon::join(a, b);
    #[cfg(not(feature = "parallel"))]
    return (a(), b());
}

/// `f` applied to every item, results in item order.
pub(crate) fn map<T: Sync, R: Send>(
    items: &[T],
    f: impl Fn(usize, &T) -> R + Sync + Send,
) -> Vec<R> {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        items.par_iter().enumerate().map(|(i, t)| f(i, t)).collect()
    }
    #[cfg(not(feature = "parallel"))]
    items.iter().enumerate().map(|(i, t)| f(i, t)).collect()
}

/// `f(0), …, f(n − 1)`, in that order.
pub(crate) fn map_range<R: Send>(n: usize, f: impl Fn(usize) -> R + Sync + Send) -> Vec<R> {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        (0..n).into_par_iter().map(f).collect()
    }
    #[cfg(not(feature = "parallel"))]
    (0..n).map(f).collect()
}

/// `f(chunk index, chunk)` over consecutive column blocks of `width` columns (the last may be
/// narrower), in parallel where threads are available.
pub(crate) fn for_each_col_chunk(
    m: MatMut<'_, f64>,
    width: usize,
    f: impl Fn(usize, MatMut<'_, f64>) + Sync + Send,
) {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        m.par_col_chunks_mut(width)
            .enumerate()
            .for_each(|(i, c)| f(i, c));
    }
    #[cfg(not(feature = "parallel"))]
    {
        let (mut rest, mut i) = (m, 0);
        while rest.ncols() > 0 {
            let w = width.min(rest.ncols());
            let (chunk, tail) = rest.split_at_col_mut(w);
            f(i, chunk);
            (rest, i) = (tail, i + 1);
        }
    }
}

/// `f(chunk index, chunk)` over consecutive row blocks of `rows` rows (the last may be shorter),
/// in parallel where threads are available.
pub(crate) fn for_each_row_chunk(
    m: MatMut<'_, f64>,
    rows: usize,
    f: impl Fn(usize, MatMut<'_, f64>) + Sync + Send,
) {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        m.par_row_chunks_mut(rows)
            .enumerate()
            .for_each(|(i, c)| f(i, c));
    }
    #[cfg(not(feature = "parallel"))]
    {
        let (mut rest, mut i) = (m, 0);
        while rest.nrows() > 0 {
            let r = rows.min(rest.nrows());
            let (chunk, tail) = rest.split_at_row_mut(r);
            f(i, chunk);
            (rest, i) = (tail, i + 1);
        }
    }
}

/// A pool of `threads` workers that [`Pool::install`] runs work on (rayon's pool with the
/// `parallel` feature; the calling thread without it).
pub(crate) struct Pool {
    #[cfg(feature = "parallel")]
    pool: rayon::ThreadPool,
}

impl Pool {
    /// A pool of `threads` workers, or `None` when the workers cannot be started.
    pub(crate) fn new(threads: usize) -> Option<Pool> {
        #[cfg(feature = "parallel")]
        return rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .ok()
            .map(|pool| Pool { pool });
        #[cfg(not(feature = "parallel"))]
        {
            let _ = threads;
            Some(Pool {})
        }
    }

    /// Runs `f` on the pool (so the helpers above use its workers).
    pub(crate) fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        #[cfg(feature = "parallel")]
        return self.pool.install(f);
        #[cfg(not(feature = "parallel"))]
        return f();
    }
}
