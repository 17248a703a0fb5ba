//! The small HTML helpers shared by the pages geoswim writes (the diagnosis report and the
//! demo's index): escaping of text and attribute values.

/// `s` with `&`, `<`, `>` and `"` replaced by their character references, safe in element text
/// and in double-quoted attribute values.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::esc;

    #[test]
    fn every_special_character_is_escaped_once() {
        assert_eq!(esc(r#"a<b & "c">"#), "a&lt;b &amp; &quot;c&quot;&gt;");
        assert_eq!(esc("&amp;"), "&amp;amp;");
        assert_eq!(esc("α ∈ [0, 1]"), "α ∈ [0, 1]");
    }
}
