//! Work spread over the machine's cores (at most [`MAX_THREADS`]), with results that do not
//! depend on how many there are.
//!
//! The stages split their work into pieces fixed by the data alone (the band search's
//! candidates, an envelope's blocks); this module only decides which thread computes
//! which piece. Results come back in the pieces' order, so a run on one core and a run on two
//! give the same bits. `std::thread::scope` is enough: the pieces are few and large (tens of
//! milliseconds each), so a thread pool would buy nothing.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Most threads a stage uses: the target machine has two cores, and the CLI's parser thread
/// runs beside them.
pub const MAX_THREADS: usize = 2;

/// Threads to use: the cores available, at most [`MAX_THREADS`].
pub(crate) fn threads() -> usize {
    std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(MAX_THREADS)
}

/// `f` over every item on up to `threads` threads (each takes the next item not yet taken),
/// results in the items' order.
pub(crate) fn map<T, R, F>(items: &[T], threads: usize, f: F) -> Vec<R>
where
    T: Sync,
    R: Send,
    F: Fn(&T) -> R + Sync,
{
    let threads = threads.clamp(1, items.len().max(1));
    if threads == 1 {
        return items.iter().map(f).collect();
    }
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<R>>> = items.iter().map(|_| Mutex::new(None)).collect();
    let work = || loop {
        let i = next.fetch_add(1, Ordering::Relaxed);
        let Some(item) = items.get(i) else { break };
        let r = f(item);
        *slots[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
    };
    std::thread::scope(|s| {
        for _ in 1..threads {
            s.spawn(work);
        }
        work();
    });
    slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .unwrap_or_else(|e| e.into_inner())
                .expect("every item was computed")
        })
        .collect()
}

/// `a` and `b`, on two threads when `threads` ≥ 2, else one after the other.
pub(crate) fn join<A, B, FA, FB>(threads: usize, a: FA, b: FB) -> (A, B)
where
    A: Send,
    B: Send,
    FA: FnOnce() -> A + Send,
    FB: FnOnce() -> B + Send,
{
    if threads < 2 {
        let ra = a();
        return (ra, b());
    }
    std::thread::scope(|s| {
        let hb = s.spawn(b);
        let ra = a();
        // A panic in `b` is a bug; pass it on.
        let rb = hb.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
        (ra, rb)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_keeps_the_items_order_on_any_number_of_threads() {
        let items: Vec<u64> = (0..37).collect();
        let serial = map(&items, 1, |&x| x * x + 1);
        assert_eq!(serial, items.iter().map(|&x| x * x + 1).collect::<Vec<_>>());
        for t in [2, 3, 8] {
            assert_eq!(map(&items, t, |&x| x * x + 1), serial);
        }
        assert!(map(&[] as &[u64], 2, |&x| x).is_empty());
    }

    #[test]
    fn join_returns_both_results_in_order() {
        for t in [1, 2] {
            assert_eq!(join(t, || 3, || "b"), (3, "b"));
        }
    }
}
