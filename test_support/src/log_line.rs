//! Reading our nodes' one-line reports (`key=value` words, e.g. the simulator's final
//! `simulation stopped (done) t=… steps=… missed=…` line).

use std::str::FromStr;

/// The value of `key` in a line of `key=value` words, parsed as `T`; `None` if the key is
/// missing or its value does not parse.
pub fn log_field<T: FromStr>(line: &str, key: &str) -> Option<T> {
    line.split_whitespace()
        .filter_map(|w| w.split_once('='))
        .find(|(k, _)| *k == key)
        .and_then(|(_, v)| v.parse().ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_found_by_key_and_parsed() {
        let line = "INFO simulation stopped (done) t=1.14 steps=1140 missed=0 rate=x";
        assert_eq!(log_field::<u64>(line, "steps"), Some(1140));
        assert_eq!(log_field::<f64>(line, "t"), Some(1.14));
        assert_eq!(log_field::<u64>(line, "late"), None);
        assert_eq!(log_field::<f64>(line, "rate"), None);
    }
}
