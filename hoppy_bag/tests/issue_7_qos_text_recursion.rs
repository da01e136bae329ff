//! Issue 7 (found while writing the bag reader): `qos_profiles_from_yaml` on a text that is a
//! plain YAML string (not a list) recursed forever, because metadata before version 9 stores
//! the profiles as a string and the parser re-parsed any string it found. Cause: the string
//! case applied at every level. Fix: only a string at the metadata level is re-parsed; a YAML
//! document that is itself a string is not a profile list.

#[test]
fn a_plain_string_is_not_a_profile_list() {
    assert_eq!(hoppy_bag::qos_profiles_from_yaml("just text"), None);
    assert_eq!(hoppy_bag::qos_profiles_from_yaml("\"- history: 1\""), None);
    assert_eq!(hoppy_bag::qos_profiles_from_yaml(""), Some(vec![]));
}
