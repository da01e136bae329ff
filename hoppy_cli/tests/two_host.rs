//! Simulator and controller on two "hosts": two network namespaces joined by a veth pair, each
//! its own process tree. In lockstep the hop table must be identical, digit for digit, to the
//! in-process loop (and so to the one-host `hoppy run`), and the loop rate across the veth is
//! printed. Two ways to find each other:
//!
//! - `ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`: multicast over the veth;
//! - `ROS_STATIC_PEERS`, with multicast off on the link (as on networks that drop it): host A
//!   `SUBNET` naming host B, host B `LOCALHOST` naming nobody (Jazzy's table: such nodes
//!   communicate; B answers the host that contacted it). Without the static peer, the same
//!   link finds nothing (checked first, on domain 1).
//!
//! Host A (the test's own network namespace) runs `hoppy run --external-controller` (the
//! simulator and the monitor); host B (a child network namespace made with `unshare -n`) runs
//! `hoppy_controller_node`. Outside a private namespace the whole procedure runs inside
//! `scripts/netns` (a user + network namespace, where we hold CAP_NET_ADMIN). The test skips,
//! saying why, only when that capability is missing: no `ip` or `unshare` command, or the
//! kernel refuses a veth pair.

use std::path::{Path, PathBuf};

use hoppy_test_support::{in_process_hop_table, log_field, netns_command, TempDir};

/// Host A's and host B's addresses on the veth link.
const ADDR_A: &str = "10.231.7.1/24";
const ADDR_B: &str = "10.231.7.2/24";

/// The procedure, run by bash inside one user + network namespace. Arguments: the `hoppy`
/// binary, the directory of the node binaries, an output directory. Prints `SKIP: reason`
/// and exits 0 when the namespace cannot make a veth pair.
const SCRIPT: &str = r#"
set -euo pipefail
HOPPY=$1; BIN=$2; OUT=$3; MODE=$4
ADDR_A='"$ADDR_A"'; ADDR_B='"$ADDR_B"'
for c in ip unshare; do
  command -v $c >/dev/null || { echo "SKIP: no \`$c\` command"; exit 0; }
done
ip link set lo up
if ! ip link add hoppy_a type veth peer name hoppy_b 2>"$OUT/veth.err"; then
  echo "SKIP: cannot create a veth pair here: $(cat "$OUT/veth.err")"; exit 0
fi
# How each host finds the other: multicast routes, or no multicast and static peers.
if [ "$MODE" = multicast ]; then
  LINK_B="ip route add 224.0.0.0/4 dev hoppy_b"; LINK_A="ip route add 224.0.0.0/4 dev hoppy_a"
  ENV_B="ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET"; ENV_A="ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET"
else
  LINK_B="ip link set hoppy_b multicast off"; LINK_A="ip link set hoppy_a multicast off"
  ENV_B="ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"
  ENV_A="ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET ROS_STATIC_PEERS=${ADDR_B%/*}"
fi
# Host B: its own network namespace; it waits for its end of the link, then runs the controller.
unshare -n bash -c '
  set -e
  for i in $(seq 1 400); do ip link show hoppy_b >/dev/null 2>&1 && break; sleep 0.025; done
  ip link set lo up
  ip addr add '"$ADDR_B"' dev hoppy_b
  ip link set hoppy_b up
  '"$LINK_B"'
  if [ '"$MODE"' = static ]; then
    # The control: a controller on domain 1 that names no peer.
    # (Killed at the end; `timeout` in case the script dies first.)
    ROS_DOMAIN_ID=1 ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET timeout 15 "$0" --ros-args -p speed:=1.0 \
      >"'"$OUT"'/control_controller.log" 2>&1 &
    echo $! >"'"$OUT"'/control.pid"
  fi
  exec env '"$ENV_B"' "$0" --ros-args -p speed:=1.0' "$BIN/hoppy_controller_node" >"$OUT/controller.log" 2>&1 &
REMOTE=$!
trap 'kill -INT $REMOTE 2>/dev/null || true' EXIT
# Wait until the child is in its own namespace, then hand it its end of the link.
SELF_NS=$(readlink /proc/self/ns/net)
for i in $(seq 1 400); do
  [ "$(readlink /proc/$REMOTE/ns/net 2>/dev/null)" != "$SELF_NS" ] && break; sleep 0.025
done
ip link set hoppy_b netns $REMOTE
ip addr add '"$ADDR_A"' dev hoppy_a
ip link set hoppy_a up
$LINK_A
echo "host A: $(ip -brief addr show hoppy_a)" >"$OUT/hosts.txt"
if [ "$MODE" = static ]; then
  # The control: without static peers on either side nothing crosses this link (domain 1).
  if env ROS_DOMAIN_ID=1 ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET "$HOPPY" run --external-controller \
      --hops 2 --format csv --timeout 6 >"$OUT/control.csv" 2>"$OUT/control.err"; then
    echo "CONTROL FOUND THE CONTROLLER"; exit 1
  fi
fi
env $ENV_A "$HOPPY" run --external-controller --hops 6 --format csv \
  --timeout 120 --verbose >"$OUT/run.csv" 2>"$OUT/run.err"
kill -INT $REMOTE
wait $REMOTE || true
[ -f "$OUT/control.pid" ] && kill "$(cat "$OUT/control.pid")" 2>/dev/null || true
# Both ends go (the next test makes the pair again).
ip link del hoppy_a 2>/dev/null || true
trap - EXIT
echo DONE
"#;

fn hoppy_exe() -> &'static str {
    env!("CARGO_BIN_EXE_hoppy")
}

/// Where `hoppy run` finds the node binaries: as `hoppy run` itself looks.
fn bin_dir() -> PathBuf {
    std::env::var_os("HOPPY_BIN_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            Path::new(hoppy_exe())
                .parent()
                .map(Path::to_path_buf)
                .unwrap_or_default()
        })
}

#[test]
fn simulator_and_controller_on_two_hosts_hop_as_on_one() {
    two_hosts("multicast");
}

/// The same without multicast on the link: the hosts find each other through host A's
/// `ROS_STATIC_PEERS` only (RustDDS patch 15), host B with `LOCALHOST` discovery.
#[test]
fn two_hosts_without_multicast_find_each_other_through_static_peers() {
    two_hosts("static");
}

/// One two-host lockstep run, the hosts finding each other by `mode` (`multicast` or
/// `static`); panics unless the hop table is the in-process one.
fn two_hosts(mode: &str) {
    // One at a time: both make the same veth pair in the same namespace.
    static ONE_LINK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one = ONE_LINK.lock().unwrap_or_else(|e| e.into_inner());
    let ctrl = bin_dir().join("hoppy_controller_node");
    assert!(
        ctrl.is_file() && bin_dir().join("hoppy_sim_node").is_file(),
        "the node binaries are not in {} (cargo build --release --bins, or set HOPPY_BIN_DIR)",
        bin_dir().display()
    );
    let out_dir = TempDir::new("two_host");
    let out = out_dir.path();
    let script = SCRIPT
        .replace("'\"$ADDR_B\"'", ADDR_B)
        .replace("'\"$ADDR_A\"'", ADDR_A);
    let bin = bin_dir();
    let result = netns_command("bash")
        .args([
            "-c",
            &script,
            "two_host",
            hoppy_exe(),
            bin.to_str().expect("utf-8 path"),
            out.to_str().expect("utf-8 path"),
            mode,
        ])
        .output()
        .expect("running bash");
    let stdout = String::from_utf8_lossy(&result.stdout);
    let read = |name: &str| std::fs::read_to_string(out.join(name)).unwrap_or_default();
    if let Some(reason) = stdout.lines().find_map(|l| l.strip_prefix("SKIP: ")) {
        eprintln!("two_host: skipped: {reason}");
        return;
    }
    assert!(
        result.status.success() && stdout.contains("DONE"),
        "two-host run ({mode}) failed ({}):\n{stdout}\n{}\n--- hoppy run:\n{}\n--- controller (host B):\n{}\n--- control run:\n{}",
        result.status,
        String::from_utf8_lossy(&result.stderr),
        read("run.err"),
        read("controller.log"),
        read("control.err")
    );
    let over_veth = read("run.csv");
    let in_process = in_process_hop_table(hoppy_exe(), 6, "csv");
    assert_eq!(
        over_veth.lines().count(),
        7,
        "header and 6 hops expected:\n{over_veth}\n{}",
        read("run.err")
    );
    assert_eq!(
        over_veth, in_process,
        "lockstep across hosts must be deterministic"
    );
    let run_err = read("run.err");
    let last = run_err
        .lines()
        .rev()
        .find(|l| l.contains("simulation stopped"))
        .unwrap_or_default();
    // The controller really was on the other host: it answered every step there.
    let log = read("controller.log");
    let answered = log
        .lines()
        .find(|l| l.contains("hoppy_controller stopped"))
        .and_then(|l| log_field::<f64>(l, "answered"));
    let steps = log_field::<f64>(last, "steps");
    assert!(
        steps.is_some() && answered >= steps,
        "host B answered {answered:?} of {steps:?} steps:\n{log}"
    );
    let rate = log_field::<f64>(last, "loop_rate").unwrap_or(f64::NAN);
    assert_eq!(log_field::<f64>(last, "missed"), Some(0.0), "{last}");
    eprintln!(
        "two_host ({mode}): {}; lockstep across the veth: loop rate {rate:.2}x real time, round trip p50 {:.0} us, p99 {:.0} us",
        read("hosts.txt").trim(),
        log_field::<f64>(last, "latency_p50_us").unwrap_or(f64::NAN),
        log_field::<f64>(last, "latency_p99_us").unwrap_or(f64::NAN),
    );
}
