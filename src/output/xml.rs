//! XML text for our VTK and SVG writers: escaping attribute values, and reading one
//! attribute back from a tag (for the `.pvd` collection of a run being resumed).

/// Escapes text for an XML attribute value.
pub(crate) fn xml_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// Undoes [`xml_escape`] (and numeric character references).
fn xml_unescape(text: &str) -> Option<String> {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(amp) = rest.find('&') {
        out.push_str(&rest[..amp]);
        let semi = rest[amp..].find(';')? + amp;
        let entity = &rest[amp + 1..semi];
        let c = match entity {
            "amp" => '&',
            "lt" => '<',
            "gt" => '>',
            "quot" => '"',
            "apos" => '\'',
            _ => {
                let code = if let Some(hex) = entity.strip_prefix("#x") {
                    u32::from_str_radix(hex, 16).ok()?
                } else {
                    entity.strip_prefix('#')?.parse().ok()?
                };
                char::from_u32(code)?
            }
        };
        out.push(c);
        rest = &rest[semi + 1..];
    }
    out.push_str(rest);
    Some(out)
}

/// The value of attribute `name` in the text of one tag.
pub(crate) fn attribute(tag: &str, name: &str) -> Option<String> {
    let mut rest = tag;
    loop {
        let at = rest.find(name)?;
        let before_ok = at == 0 || rest[..at].ends_with(char::is_whitespace);
        let after = rest[at + name.len()..].trim_start();
        if before_ok {
            if let Some(value) = after.strip_prefix('=') {
                let value = value.trim_start();
                let quote = value.chars().next().filter(|q| *q == '"' || *q == '\'')?;
                let end = value[1..].find(quote)? + 1;
                return xml_unescape(&value[1..end]);
            }
        }
        rest = &rest[at + name.len()..];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escaped_attributes_read_back() {
        let name = r#"odd & "name" <'x'>.vtp"#;
        let tag = format!(r#" group="" file="{}" part="0""#, xml_escape(name));
        assert_eq!(attribute(&tag, "file").as_deref(), Some(name));
        assert_eq!(attribute(&tag, "group").as_deref(), Some(""));
        assert_eq!(attribute(" a='&#x41;&#66;'", "a").as_deref(), Some("AB"));
        assert_eq!(attribute(" xfile=\"1\"", "file"), None);
    }
}
