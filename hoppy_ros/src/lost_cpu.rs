//! How much of a wall-clock interval the calling thread could not use at all: time it
//! neither ran nor waited for its CPU. On a VM that is the hypervisor running something else
//! on this vCPU (steal time); it is also a stopped process (SIGSTOP, a debugger).
//!
//! Why a realtime loop wants it: a thread that *polls* through an interval accounts for all of
//! it otherwise. It ran, or it was runnable while another task of its CPU ran (its controller,
//! when both nodes share one CPU). What is left was taken from every task of that CPU alike,
//! so a deadline that passed in it says nothing about the software. Measured on this VM: the
//! misses left in 60 s realtime runs had about 1 ms of such time each in their 1 ms wait, in
//! bursts of a few seconds, and the kernel's own steal counter rose by as much
//! (hoppy_cli/LOOP.md). A thread that *blocks* would count its sleep here too, so an interval
//! in which the thread blocked (a voluntary context switch) has no answer.
//!
//! Linux only: run time from `CLOCK_THREAD_CPUTIME_ID` (exact at the call, and without steal
//! time when the kernel accounts it, `CONFIG_PARAVIRT_TIME_ACCOUNTING`), waiting time from
//! `/proc/thread-self/schedstat`, blocking from `getrusage(RUSAGE_THREAD)`'s voluntary
//! context switches (a `sched_yield` is not one). A kernel that counts steal as run time
//! shows none lost: the conservative way round.

use std::fs::File;
use std::os::unix::fs::FileExt;
use std::time::{Duration, Instant};

/// The calling thread's CPU accounting, opened once on that thread.
#[derive(Debug)]
pub struct LostCpu {
    /// `/proc/thread-self/schedstat` of the opening thread (it stays that thread's file).
    schedstat: File,
}

/// A reading of [`LostCpu`]: wall time, time run and time waited for the CPU.
#[derive(Debug, Clone, Copy)]
pub struct CpuMark {
    wall: Instant,
    ran_ns: u64,
    waited_ns: u64,
    blocked: libc::c_long,
}

impl LostCpu {
    /// Opens the calling thread's accounting; readings must be taken on the same thread.
    pub fn open() -> std::io::Result<LostCpu> {
        Ok(LostCpu {
            schedstat: File::open("/proc/thread-self/schedstat")?,
        })
    }

    /// Now. `None` if the kernel would not tell.
    pub fn mark(&self) -> Option<CpuMark> {
        let blocked = voluntary_switches()?;
        let waited_ns = self.waited_ns()?;
        let ran_ns = thread_cpu_ns()?;
        Some(CpuMark {
            wall: Instant::now(),
            ran_ns,
            waited_ns,
            blocked,
        })
    }

    /// Wall time since `since` that this thread neither ran nor waited to run. `None` if the
    /// kernel would not tell, or if the thread blocked in between (its sleep would count).
    pub fn lost_since(&self, since: &CpuMark) -> Option<Duration> {
        let now = self.mark()?;
        if now.blocked != since.blocked {
            return None;
        }
        let wall = now.wall.saturating_duration_since(since.wall);
        let used = (now.ran_ns.saturating_sub(since.ran_ns))
            .saturating_add(now.waited_ns.saturating_sub(since.waited_ns));
        Some(wall.saturating_sub(Duration::from_nanos(used)))
    }

    /// Time spent runnable but not running (the second field), in ns.
    fn waited_ns(&self) -> Option<u64> {
        let mut buf = [0u8; 96];
        let n = self.schedstat.read_at(&mut buf, 0).ok()?;
        let text = std::str::from_utf8(&buf[..n]).ok()?;
        text.split_whitespace().nth(1)?.parse().ok()
    }
}

/// How often the calling thread has blocked (voluntary context switches).
fn voluntary_switches() -> Option<libc::c_long> {
    thread_usage().map(|u| u.ru_nvcsw)
}

/// `getrusage(RUSAGE_THREAD)` of the calling thread (its context switches, here and in
/// `spin_backoff`).
pub(crate) fn thread_usage() -> Option<libc::rusage> {
    // SAFETY: rusage is plain data; zeroed is a valid value.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: `usage` is a valid rusage that lives for the call.
    (unsafe { libc::getrusage(libc::RUSAGE_THREAD, &mut usage) } == 0).then_some(usage)
}

/// CPU time the calling thread has run, in ns.
fn thread_cpu_ns() -> Option<u64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid timespec that lives for the call.
    if unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) } != 0 {
        return None;
    }
    Some(ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_thread_that_slept_has_no_answer() {
        let cpu = LostCpu::open().unwrap();
        let mark = cpu.mark().unwrap();
        std::thread::sleep(Duration::from_millis(30));
        // Its 30 ms of sleep are neither run nor waiting time: they must not pass as lost.
        assert_eq!(cpu.lost_since(&mark), None);
    }

    #[test]
    fn a_thread_that_polls_uses_most_of_its_time() {
        let cpu = LostCpu::open().unwrap();
        let mark = cpu.mark().unwrap();
        let until = Instant::now() + Duration::from_millis(30);
        while Instant::now() < until {
            std::thread::yield_now();
        }
        let lost = cpu.lost_since(&mark).unwrap();
        // All of it, but for time the hypervisor took (rarely more than a few ms here).
        assert!(lost < Duration::from_millis(15), "{lost:?}");
    }
}
