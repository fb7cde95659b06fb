//! zstd compression of MCAP chunks on a few threads, handed back in the order they were given.
//!
//! Each chunk is one independent zstd frame made by single-threaded zstd at a fixed level, so a
//! chunk's compressed bytes depend only on its uncompressed bytes and the level: the file is the
//! same whatever the number of threads, the machine or `batch -j` (issue #19, "compression that
//! scales"). zstd's own multithreaded mode, used before, gives that guarantee too but made
//! `import` wait: on a loaded machine each of its many hand-offs between threads waited for a
//! core, and its job buffers were the largest item of `process`'s heap.
//!
//! Work is bounded: at most [`Pool::limit`] chunks are queued or being compressed at any time,
//! so memory is a few chunks whatever the file's size. The thread that submits chunks
//! compresses queued ones itself while it waits for the oldest result instead of sleeping, so
//! with one thread, or with busy workers, nothing waits for a core that is not coming.

use std::collections::{BTreeMap, VecDeque};
use std::io;
use std::sync::{Condvar, Mutex, MutexGuard, PoisonError};

/// One compressed chunk, with the buffer that held its uncompressed bytes (handed back for the
/// next chunk: no new allocation per chunk).
#[derive(Debug)]
pub(crate) struct Compressed {
    /// The chunk's zstd frame.
    pub data: Vec<u8>,
    /// CRC-32 of the uncompressed bytes (the chunk record's `uncompressed_crc`).
    pub uncompressed_crc: u32,
    /// The uncompressed bytes, as submitted.
    pub input: Vec<u8>,
}

/// Queue and results shared by the submitting thread and the workers.
#[derive(Default)]
struct State {
    /// Chunks not yet started, by sequence number (oldest first).
    jobs: VecDeque<(u64, Vec<u8>)>,
    /// Chunks compressed and not yet handed back, by sequence number.
    results: BTreeMap<u64, io::Result<Compressed>>,
    /// Set when no more chunks will come: workers return.
    closed: bool,
}

#[derive(Default)]
struct Shared {
    state: Mutex<State>,
    /// A job was queued, or the queue closed.
    work: Condvar,
    /// A result was stored.
    done: Condvar,
}

impl Shared {
    /// The state, even if a thread panicked while holding it (the panic is propagated by the
    /// scope; what is left is only read to finish).
    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// One reusable zstd context and its level (a context is created once per thread, not per
/// chunk), with a reusable output buffer of zstd's worst-case size.
struct Context {
    level: i32,
    zstd: Option<zstd::bulk::Compressor<'static>>,
    scratch: Vec<u8>,
}

impl Context {
    fn new(level: i32) -> Self {
        Context { level, zstd: None, scratch: Vec::new() }
    }

    fn compress(&mut self, input: Vec<u8>) -> io::Result<Compressed> {
        let zstd = match &mut self.zstd {
            Some(z) => z,
            None => self.zstd.insert(zstd::bulk::Compressor::new(self.level)?),
        };
        self.scratch.clear();
        self.scratch.reserve(zstd::zstd_safe::compress_bound(input.len()));
        zstd.compress_to_buffer(&input[..], &mut self.scratch)?;
        // Held until written in order: only its own size (about 40 % of the input), not the
        // worst case.
        let data = self.scratch.clone();
        Ok(Compressed { data, uncompressed_crc: crc32fast::hash(&input), input })
    }
}

/// The submitting side of the compression: chunks in, compressed chunks out in submission order.
pub(crate) struct Pool<'s> {
    shared: &'s Shared,
    own: Context,
    /// Sequence number of the next chunk submitted.
    submitted: u64,
    /// Sequence number of the next chunk handed back.
    next_out: u64,
    /// Most chunks queued or in compression at once.
    limit: u64,
}

impl Pool<'_> {
    /// Queues `input` for compression. When that makes more than [`Pool::limit`] chunks
    /// outstanding, waits for (or compresses) the oldest and returns it: the caller writes it.
    pub fn submit(&mut self, input: Vec<u8>) -> Option<io::Result<Compressed>> {
        {
            let mut s = self.shared.lock();
            s.jobs.push_back((self.submitted, input));
        }
        self.shared.work.notify_one();
        self.submitted += 1;
        if self.submitted - self.next_out > self.limit { self.next() } else { None }
    }

    /// The oldest chunk not yet handed back (`None` once every submitted chunk was): from the
    /// results if a worker finished it, else compressed here, queued jobs first.
    pub fn next(&mut self) -> Option<io::Result<Compressed>> {
        if self.next_out == self.submitted {
            return None;
        }
        let mut s = self.shared.lock();
        loop {
            if let Some(r) = s.results.remove(&self.next_out) {
                self.next_out += 1;
                return Some(r);
            }
            if let Some((seq, input)) = s.jobs.pop_front() {
                drop(s);
                let r = self.own.compress(input);
                s = self.shared.lock();
                s.results.insert(seq, r);
                continue;
            }
            // Every outstanding chunk is with a worker.
            s = self.shared.done.wait(s).unwrap_or_else(PoisonError::into_inner);
        }
    }
}

/// A worker: compresses queued chunks until the queue is closed.
fn work(shared: &Shared, level: i32) {
    let mut ctx = Context::new(level);
    loop {
        let (seq, input) = {
            let mut s = shared.lock();
            loop {
                if let Some(job) = s.jobs.pop_front() {
                    break job;
                }
                if s.closed {
                    return;
                }
                s = shared.work.wait(s).unwrap_or_else(PoisonError::into_inner);
            }
        };
        let r = ctx.compress(input);
        shared.lock().results.insert(seq, r);
        shared.done.notify_all();
    }
}

/// Closes the queue when the submitting side is done, even by a panic (the workers return and
/// the scope can join them).
struct CloseOnDrop<'s>(&'s Shared);

impl Drop for CloseOnDrop<'_> {
    fn drop(&mut self) {
        self.0.lock().closed = true;
        self.0.work.notify_all();
    }
}

/// Runs `f` with a [`Pool`] of `threads` compressing threads in all (the caller's and
/// `threads - 1` workers; at least the caller's) at zstd `level`, at most one chunk outstanding
/// per worker (at least one): with the chunk being filled, that keeps every worker busy while
/// the caller fills the next, and memory at `threads` chunks. The workers end when `f` returns.
pub(crate) fn with_pool<R>(threads: usize, level: i32, f: impl FnOnce(&mut Pool<'_>) -> R) -> R {
    let shared = Shared::default();
    let workers = threads.max(1) - 1;
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| work(&shared, level));
        }
        let _close = CloseOnDrop(&shared);
        let mut pool =
            Pool { shared: &shared, own: Context::new(level), submitted: 0, next_out: 0, limit: workers.max(1) as u64 };
        f(&mut pool)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Chunks come back in submission order, each the single-threaded zstd frame of its input,
    /// whatever the number of threads; never more than `threads + 1` outstanding.
    #[test]
    fn in_order_and_the_same_frames_with_any_thread_count() {
        let inputs: Vec<Vec<u8>> =
            (0..23u32).map(|k| (0..(1000 + 977 * k)).map(|i| ((i * 7 + k) % 251) as u8).collect()).collect();
        let run = |threads| {
            with_pool(threads, 1, |pool| {
                let mut out = Vec::new();
                for input in &inputs {
                    if let Some(c) = pool.submit(input.clone()) {
                        out.push(c.unwrap());
                    }
                    assert!(pool.submitted - pool.next_out <= threads as u64);
                }
                while let Some(c) = pool.next() {
                    out.push(c.unwrap());
                }
                out
            })
        };
        let one = run(1);
        assert_eq!(one.len(), inputs.len());
        for (c, input) in one.iter().zip(&inputs) {
            assert_eq!(&c.input, input);
            assert_eq!(zstd::bulk::decompress(&c.data, input.len()).unwrap(), *input);
            assert_eq!(c.uncompressed_crc, crc32fast::hash(input));
        }
        for threads in [2, 3, 4] {
            let other = run(threads);
            assert!(other.iter().map(|c| &c.data).eq(one.iter().map(|c| &c.data)), "{threads} threads");
        }
    }
}
