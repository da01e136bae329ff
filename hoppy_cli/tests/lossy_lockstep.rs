//! Lockstep over a lossy link: with 3 % of the DDS data datagrams dropped at random
//! (nftables; discovery spared), `hoppy run` still gives the in-process hop table digit for
//! digit, because every lost sample or answer is resent and repaired, not replaced by a guess.
//!
//! Runs in a network namespace of its own (`unshare -n`, inside the test namespace), so the
//! loss touches nothing else.

use hoppy_test_support::{in_process_hop_table, log_field, netns_command};

/// Drops `PERCENT` % of the datagrams to RTPS user-traffic unicast ports of domain 0 (7411,
/// 7413, ...: 7400 + 11 + 2 x participant; discovery uses the even ports and 7400), then runs
/// `hoppy run`. Arguments: the `hoppy` binary, the loss in percent.
const SCRIPT: &str = r#"
set -euo pipefail
command -v nft >/dev/null || { echo "NO_NFT"; exit 3; }
exec unshare -n bash -c '
  set -euo pipefail
  ip link set lo up
  nft add table inet hoppy_loss
  nft add chain inet hoppy_loss input "{ type filter hook input priority 0; }"
  nft add rule inet hoppy_loss input udp dport 7411-7499 udp dport and 1 == 1 \
    numgen random mod 100 lt "$1" drop
  export ROS_DOMAIN_ID=0
  exec "$0" run --hops 6 --format csv --verbose --timeout 120
' "$1" "$2"
"#;

#[test]
fn lockstep_through_datagram_loss_gives_the_in_process_hop_table() {
    let hoppy = env!("CARGO_BIN_EXE_hoppy");
    let lossy = netns_command("bash")
        .args(["-c", SCRIPT, "lossy_lockstep", hoppy, "3"])
        .output()
        .expect("running bash");
    let stdout = String::from_utf8_lossy(&lossy.stdout);
    let stderr = String::from_utf8_lossy(&lossy.stderr);
    assert!(
        !stdout.contains("NO_NFT"),
        "`nft` is missing: scripts/setup installs it (Debian package nftables)"
    );
    assert!(
        lossy.status.success(),
        "hoppy run through loss failed ({}):\n{stderr}",
        lossy.status
    );
    assert_eq!(stdout, in_process_hop_table(hoppy, 6, "csv"));
    // The loss was real and repaired by resending: the simulator's final line counts it.
    let last = stderr
        .lines()
        .rfind(|l| l.contains("simulation stopped"))
        .unwrap_or_else(|| panic!("no final simulator line in:\n{stderr}"));
    assert!(
        log_field::<u64>(last, "resends").is_some_and(|n| n > 0),
        "{last}"
    );
    assert_eq!(log_field::<u64>(last, "missed"), Some(0), "{last}");
}
