#!/usr/bin/env bash
# Regenerates golden_frames.txt from the Rust encoder (tests/common/golden.rs lists the frames).
# tests/golden.rs fails if the file and the encoder disagree, and checks the C module against it.
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo run -q -p hoppy_driver_node --example gen_golden > tests/data/golden_frames.txt
