//! Where and how a node's threads are scheduled: the `cpu_affinity` parameter of every node
//! (an integer array, as ros2_control's controller manager has; empty: wherever the kernel
//! puts them) and `scheduling_policy` (`other`, Linux's default, or `batch`).
//!
//! Why a node would want them: a lockstep loop, and a realtime step once its sample is out,
//! is one chain of threads (the simulator, its DDS event loop, the controller's event loop,
//! the controller, back), each woken by the one before. Spread over the cores, each hand-off
//! can wake a halted CPU; this VM halts idle vCPUs at once, and waking one costs more than
//! the hand-off. On one CPU each hand-off is a context switch. And a thread woken on the CPU
//! of its waker preempts it: the controller's DDS thread, woken by the simulator's `/contact`,
//! ran before the simulator had sent `/joint_states`, and was woken again for it. A
//! `SCHED_BATCH` thread does not preempt the thread that wakes it, so each node finishes what
//! it is sending before the other runs. Measured (hoppy_cli/LOOP.md): lockstep 12.7-13.7x
//! real time spread over the cores, 20.4-20.8x on one CPU, 27.5-28x on one CPU with both
//! nodes `batch`.
//!
//! And `nice` (-20 to 19, Linux's default 0): the weight of the node's threads against
//! other work on the same CPUs. A realtime loop at 1 kHz needs the CPU within a fraction of a
//! period whenever its sample comes; with two busy loops beside it on this 2-core VM, 76-102
//! of 60 000 steps ran on a late command at nice 0 and 3-13 at nice -20 (hoppy_cli/LOOP.md,
//! session 29). Unlike `SCHED_FIFO` it cannot starve the machine (a polling node at nice -20
//! still yields), and it needs the same privilege as lowering any nice value: root
//! (`CAP_SYS_NICE`) or an `RLIMIT_NICE` that allows it (`ulimit -e`,
//! `/etc/security/limits.conf`).
//!
//! All three apply to every thread of the process, those already running (RustDDS's) and, by
//! inheritance, those started later.

use std::time::{Duration, Instant};

use crate::error::{Result, RosError};

/// The CPUs this process may run on (its affinity mask), in increasing order.
pub fn allowed_cpus() -> Result<Vec<usize>> {
    affinity_of(0).map_err(|e| io_err("reading the CPU affinity", e))
}

/// The affinity mask of thread `tid` (0: the calling thread), in increasing order.
fn affinity_of(tid: libc::pid_t) -> std::io::Result<Vec<usize>> {
    // SAFETY: cpu_set_t is plain data; zeroed is the empty set.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    // SAFETY: the pointer and size describe `set`, which lives for the call.
    let rc =
        unsafe { libc::sched_getaffinity(tid, std::mem::size_of::<libc::cpu_set_t>(), &mut set) };
    if rc != 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: CPU_ISSET reads `set` for indices below CPU_SETSIZE.
    Ok((0..libc::CPU_SETSIZE as usize)
        .filter(|&c| unsafe { libc::CPU_ISSET(c, &set) })
        .collect())
}

/// Checks a `cpu_affinity` value: every entry a CPU this process may run on. `Err` names the
/// first one that is not, and the ones that are.
pub fn check(cpus: &[i64], allowed: &[usize]) -> std::result::Result<(), String> {
    for &c in cpus {
        if !usize::try_from(c).is_ok_and(|c| allowed.contains(&c)) {
            return Err(format!(
                "CPU {c} is not one this process may run on (allowed: {allowed:?})"
            ));
        }
    }
    Ok(())
}

/// Pins every thread of this process to `cpus` (which must be allowed, see [`check`]);
/// returns how many threads were pinned.
pub fn pin_process(cpus: &[usize]) -> Result<usize> {
    // SAFETY: as in allowed_cpus.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    for &c in cpus {
        if c >= libc::CPU_SETSIZE as usize {
            return Err(io_err(
                &format!("pinning to CPU {c}"),
                std::io::Error::from(std::io::ErrorKind::InvalidInput),
            ));
        }
        // SAFETY: c < CPU_SETSIZE.
        unsafe { libc::CPU_SET(c, &mut set) };
    }
    for_each_thread(&format!("pinning to CPUs {cpus:?}"), |tid| {
        // SAFETY: the pointer and size describe `set`.
        unsafe { libc::sched_setaffinity(tid, std::mem::size_of::<libc::cpu_set_t>(), &set) }
    })
}

/// A Linux scheduling policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Policy {
    /// `SCHED_OTHER`, the default.
    Other,
    /// `SCHED_BATCH`: a woken thread does not preempt the one running. Needs no privilege.
    Batch,
    /// `SCHED_FIFO` at this priority (1-99): real-time, ahead of every `other` and `batch`
    /// thread, as ros2_control runs its control loop on a real-time kernel. Needs root
    /// (`CAP_SYS_NICE`) or an `RLIMIT_RTPRIO` of at least the priority (`ulimit -r`). A
    /// thread of it that never blocks keeps its CPU from everything else until the kernel's
    /// real-time throttling (5 % of each second by default) steps in: a polling node
    /// (`spin_wait` above 0) should not use it.
    Fifo(u8),
}

impl Policy {
    /// The policy's code and priority for `sched_setscheduler`.
    fn linux(self) -> (libc::c_int, libc::c_int) {
        match self {
            Policy::Other => (libc::SCHED_OTHER, 0),
            Policy::Batch => (libc::SCHED_BATCH, 0),
            Policy::Fifo(p) => (libc::SCHED_FIFO, libc::c_int::from(p)),
        }
    }
}

/// The `SCHED_FIFO` priority of a bare `fifo`: ros2_control's default `thread_priority`.
pub const DEFAULT_FIFO_PRIORITY: u8 = 50;

impl std::str::FromStr for Policy {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let fifo = |p: &str| match p.parse::<u8>() {
            Ok(p @ 1..=99) => Ok(Policy::Fifo(p)),
            _ => Err(format!("a fifo priority is 1 to 99, got {p:?}")),
        };
        match s {
            "other" => Ok(Policy::Other),
            "batch" => Ok(Policy::Batch),
            "fifo" => Ok(Policy::Fifo(DEFAULT_FIFO_PRIORITY)),
            _ => match s.strip_prefix("fifo:") {
                Some(p) => fifo(p),
                None => Err(format!(
                    "expected other, batch, fifo or fifo:PRIORITY, got {s:?}"
                )),
            },
        }
    }
}

/// Puts every thread of this process under `policy` (nice values are kept); returns how many
/// threads. A real-time policy the process may not take gives an error that says what would
/// allow it.
pub fn set_policy(policy: Policy) -> Result<usize> {
    for_each_thread(
        &format!("setting the scheduling policy {policy:?}"),
        policy_call(policy),
    )
    .map_err(|e| match (e, policy) {
        (RosError::Io { source, .. }, Policy::Fifo(priority)) if is_permission(&source) => io_err(
            &format!(
                "setting SCHED_FIFO priority {priority} needs root (CAP_SYS_NICE) or an \
                     RLIMIT_RTPRIO of at least {priority} (ulimit -r, \
                     /etc/security/limits.conf)"
            ),
            source,
        ),
        (e, _) => e,
    })
}

/// Whether this process may put its threads under `policy` (tried on a scratch thread, which
/// then ends; this process's own threads keep theirs).
pub fn may_set_policy(policy: Policy) -> bool {
    on_scratch_thread(move || policy_call(policy)(0) == 0)
}

/// `sched_setscheduler(tid, policy)` (tid 0: the calling thread).
fn policy_call(policy: Policy) -> impl Fn(libc::pid_t) -> libc::c_int + Send {
    let (code, priority) = policy.linux();
    move |tid| {
        let param = libc::sched_param {
            sched_priority: priority,
        };
        // SAFETY: `param` lives for the call.
        unsafe { libc::sched_setscheduler(tid, code, &param) }
    }
}

/// Runs `try_it` on a thread of its own, which then ends, so that what it changes of its
/// thread's scheduling is not kept; false if it panicked.
fn on_scratch_thread(try_it: impl FnOnce() -> bool + Send + 'static) -> bool {
    std::thread::spawn(try_it).join().unwrap_or(false)
}

/// EPERM or EACCES: the call was refused for want of privilege.
fn is_permission(e: &std::io::Error) -> bool {
    matches!(e.raw_os_error(), Some(libc::EPERM | libc::EACCES))
}

/// The lowest nice value (the largest CPU share).
pub const HIGHEST_PRIORITY_NICE: i32 = -20;

/// Sets the nice value of every thread of this process (Linux's nice is per thread; threads
/// started later inherit it); returns how many threads. Lowering it below the current value
/// needs root or `RLIMIT_NICE`: the error then says so.
pub fn set_nice(nice: i32) -> Result<usize> {
    for_each_thread(&format!("setting the nice value {nice}"), nice_call(nice)).map_err(|e| {
        match e {
            // Say what would allow it, rather than a bare EPERM.
            RosError::Io { source, .. } if is_permission(&source) => io_err(
                &format!(
                    "setting the nice value {nice} needs root (CAP_SYS_NICE) or an \
                     RLIMIT_NICE of at least {} (ulimit -e, /etc/security/limits.conf)",
                    20 - nice
                ),
                source,
            ),
            e => e,
        }
    })
}

/// Whether this process may set `nice` on its threads (tried on a scratch thread, which then
/// ends; this process's own threads keep theirs).
pub fn may_set_nice(nice: i32) -> bool {
    on_scratch_thread(move || nice_call(nice)(0) == 0)
}

/// `setpriority` of thread `tid` (0: the calling thread; Linux's nice is per thread).
fn nice_call(nice: i32) -> impl Fn(libc::pid_t) -> libc::c_int + Send {
    // SAFETY: plain syscall; PRIO_PROCESS with a thread id sets that thread's value.
    move |tid| unsafe { libc::setpriority(libc::PRIO_PROCESS, tid as libc::id_t, nice) }
}

/// The nice value of thread `tid` (0: the calling thread).
pub fn nice_of(tid: libc::pid_t) -> Result<i32> {
    // getpriority returns the nice value itself, so -1 is also a valid result: errno tells.
    // SAFETY: errno is thread-local; plain syscall.
    unsafe { *libc::__errno_location() = 0 };
    // SAFETY: plain syscall.
    let nice = unsafe { libc::getpriority(libc::PRIO_PROCESS, tid as libc::id_t) };
    let e = std::io::Error::last_os_error();
    if nice == -1 && e.raw_os_error().is_some_and(|c| c != 0) {
        return Err(io_err(
            &format!("reading the nice value of thread {tid}"),
            e,
        ));
    }
    Ok(nice)
}

/// Runs `apply` (a syscall returning 0 or -1 with errno) on every thread of this process.
fn for_each_thread(what: &str, apply: impl Fn(libc::pid_t) -> libc::c_int) -> Result<usize> {
    let mut done = std::collections::HashSet::new();
    // A thread started by one not yet done, while we go through the list, would be missed:
    // go again until a pass finds no new thread.
    for _ in 0..5 {
        let mut new = 0;
        for tid in threads()? {
            if done.contains(&tid) {
                continue;
            }
            if apply(tid) != 0 {
                let e = std::io::Error::last_os_error();
                // The thread ended between the listing and the call.
                if e.raw_os_error() == Some(libc::ESRCH) {
                    continue;
                }
                return Err(io_err(&format!("{what} (thread {tid})"), e));
            }
            done.insert(tid);
            new += 1;
        }
        if new == 0 {
            break;
        }
    }
    Ok(done.len())
}

/// The allowed CPU that was idle the longest over `sample` (from `/proc/stat`), for a loop
/// that is to be pinned to one CPU; `None` when this process may run on one CPU only (nothing
/// to choose) or `/proc/stat` cannot be read. CPUs within 10 % of the idlest count as equal,
/// and `spread` (a process id) chooses among them: runs started together (tests in
/// parallel) would otherwise all see the same idle CPUs and pile onto one.
pub fn idlest_cpu(sample: Duration, spread: usize) -> Option<usize> {
    IdleSample::start()?.idlest(sample, spread)
}

/// [`idlest_cpu`] in two halves, so that the sampling time overlaps other start-up work:
/// the first reading of `/proc/stat` now, the choice later.
#[derive(Debug)]
pub struct IdleSample {
    allowed: Vec<usize>,
    before: Vec<(usize, u64)>,
    at: Instant,
}

impl IdleSample {
    /// The first reading; `None` as for [`idlest_cpu`].
    pub fn start() -> Option<IdleSample> {
        let allowed = allowed_cpus().ok()?;
        if allowed.len() < 2 {
            return None;
        }
        let before = idle_ticks(&std::fs::read_to_string("/proc/stat").ok()?);
        Some(IdleSample {
            allowed,
            before,
            at: Instant::now(),
        })
    }

    /// The choice, over at least `sample` since [`Self::start`] (sleeps what is left).
    pub fn idlest(self, sample: Duration, spread: usize) -> Option<usize> {
        std::thread::sleep(sample.saturating_sub(self.at.elapsed()));
        let after = idle_ticks(&std::fs::read_to_string("/proc/stat").ok()?);
        let idle: Vec<(usize, u64)> = self
            .allowed
            .iter()
            .filter_map(|&c| {
                let b = self.before.iter().find(|(cpu, _)| *cpu == c)?.1;
                let a = after.iter().find(|(cpu, _)| *cpu == c)?.1;
                Some((c, a.saturating_sub(b)))
            })
            .collect();
        choose_idlest(&idle, spread)
    }
}

/// Of (cpu, idle ticks), one of those within 10 % of the most idle, by `spread`.
fn choose_idlest(idle: &[(usize, u64)], spread: usize) -> Option<usize> {
    let most = idle.iter().map(|&(_, t)| t).max()?;
    let mut near: Vec<usize> = idle
        .iter()
        .filter(|&&(_, t)| t * 10 >= most * 9)
        .map(|&(c, _)| c)
        .collect();
    near.sort_unstable();
    near.get(spread % near.len()).copied()
}

/// (cpu, idle + iowait ticks) of each `cpuN` line of `/proc/stat`.
fn idle_ticks(stat: &str) -> Vec<(usize, u64)> {
    stat.lines()
        .filter_map(|line| {
            let mut fields = line.split_whitespace();
            let cpu = fields.next()?.strip_prefix("cpu")?.parse().ok()?;
            let ticks: Vec<u64> = fields.filter_map(|f| f.parse().ok()).collect();
            // user nice system idle iowait ...
            Some((cpu, ticks.get(3)? + ticks.get(4).copied().unwrap_or(0)))
        })
        .collect()
}

fn threads() -> Result<Vec<libc::pid_t>> {
    let dir = std::fs::read_dir("/proc/self/task")
        .map_err(|e| io_err("listing this process's threads", e))?;
    Ok(dir
        .filter_map(|e| e.ok()?.file_name().to_str()?.parse().ok())
        .collect())
}

fn io_err(what: &str, source: std::io::Error) -> RosError {
    RosError::Io {
        what: what.to_string(),
        source,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_names_the_cpu_that_is_not_allowed() {
        assert!(check(&[], &[0, 1]).is_ok());
        assert!(check(&[1, 0], &[0, 1]).is_ok());
        let e = check(&[0, 3], &[0, 1]).unwrap_err();
        assert!(e.contains("CPU 3") && e.contains("[0, 1]"), "{e}");
        assert!(check(&[-1], &[0, 1]).unwrap_err().contains("CPU -1"));
    }

    #[test]
    fn the_nice_probe_leaves_this_process_as_it_was() {
        let before = nice_of(0).expect("nice");
        // Raising a nice value is always permitted; the probe's thread took it, not this one.
        assert!(may_set_nice(19));
        assert_eq!(nice_of(0).expect("nice"), before);
        // No such thread: an error, not a nice value of -1 (getpriority's ambiguous return).
        assert!(nice_of(libc::pid_t::MAX).is_err());
    }

    #[test]
    fn policy_names_are_linux_ones_and_others_are_refused() {
        assert_eq!("other".parse(), Ok(Policy::Other));
        assert_eq!("batch".parse(), Ok(Policy::Batch));
        assert_eq!("fifo".parse(), Ok(Policy::Fifo(DEFAULT_FIFO_PRIORITY)));
        assert_eq!("fifo:1".parse(), Ok(Policy::Fifo(1)));
        assert_eq!("fifo:99".parse(), Ok(Policy::Fifo(99)));
        for bad in ["fifo:0", "fifo:100", "fifo:", "fifo:-3", "fifo:high"] {
            let e = bad.parse::<Policy>().unwrap_err();
            assert!(e.contains("1 to 99"), "{bad}: {e}");
        }
        let e = "rr".parse::<Policy>().unwrap_err();
        assert!(
            e.contains("other, batch, fifo") && e.contains("\"rr\""),
            "{e}"
        );
    }

    #[test]
    fn the_idlest_cpu_wins_and_near_ties_are_spread() {
        // A busy CPU 1 (a running loop): CPU 0 or 2 whatever the spread.
        let idle = [(0, 5), (1, 0), (2, 5)];
        let chosen: Vec<_> = (0..4).map(|k| choose_idlest(&idle, k).unwrap()).collect();
        assert_eq!(chosen, [0, 2, 0, 2]);
        assert_eq!(choose_idlest(&[(0, 100), (1, 89)], 1), Some(0));
        assert_eq!(choose_idlest(&[(3, 100), (1, 91)], 1), Some(3));
        assert_eq!(choose_idlest(&[], 0), None);
    }

    #[test]
    fn idle_ticks_reads_the_per_cpu_lines_only() {
        let stat = "cpu  10 0 5 100 7 0 0 0 0 0\n\
                    cpu0 4 0 2 60 3 0 0 0 0 0\n\
                    cpu1 6 0 3 40 4 0 0 0 0 0\n\
                    intr 12345\n";
        assert_eq!(idle_ticks(stat), vec![(0, 63), (1, 44)]);
    }

    // Runs in a child process: pinning the test harness itself would pin the other tests.
    #[test]
    fn pins_and_batches_every_thread_running_and_started_later() {
        if std::env::var_os("HOPPY_AFFINITY_CHILD").is_none() {
            let exe = std::env::current_exe().unwrap();
            let out = std::process::Command::new(exe)
                .args([
                    "--exact",
                    "scheduling::tests::pins_and_batches_every_thread_running_and_started_later",
                    "--nocapture",
                ])
                .env("HOPPY_AFFINITY_CHILD", "1")
                .output()
                .unwrap();
            let stdout = String::from_utf8_lossy(&out.stdout);
            assert!(
                out.status.success() && stdout.contains("1 passed"),
                "child: {stdout}"
            );
            return;
        }
        let allowed = allowed_cpus().unwrap();
        let target = *allowed.last().unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        let (stop_tx, stop_rx) = std::sync::mpsc::channel::<()>();
        let early = std::thread::spawn(move || {
            tx.send(unsafe { libc::gettid() }).unwrap();
            stop_rx.recv().unwrap();
        });
        let early_tid = rx.recv().unwrap();
        let n = pin_process(&[target]).unwrap();
        assert!(n >= 2, "pinned {n} threads");
        assert_eq!(affinity_of(early_tid).unwrap(), vec![target]);
        assert_eq!(affinity_of(0).unwrap(), vec![target]);
        let late = std::thread::spawn(|| affinity_of(0).unwrap())
            .join()
            .unwrap();
        assert_eq!(late, vec![target]);
        assert!(set_policy(Policy::Batch).unwrap() >= 2);
        assert_eq!(
            unsafe { libc::sched_getscheduler(early_tid) },
            libc::SCHED_BATCH
        );
        let late = std::thread::spawn(|| unsafe { libc::sched_getscheduler(0) });
        assert_eq!(late.join().unwrap(), libc::SCHED_BATCH);
        stop_tx.send(()).unwrap();
        early.join().unwrap();
        assert!(pin_process(&[libc::CPU_SETSIZE as usize]).is_err());
    }
}
