//! What a study varies: `KEY=V1,V2,...` parsed into a key and its TOML values, coarse to
//! fine; the Cartesian product of the varied keys (the settings, the finest last); and the
//! one axis that is not a scene key, the particle side (`backend.particles`).

use crate::engine::ParticleBackend;
use crate::study::error::StudyError;

/// The study axis that is not a scene key: the particle side of each run, as
/// `--particles` takes it (`--vary backend.particles=native,liggghts`).
pub const BACKEND_KEY: &str = "backend.particles";

/// One varied key and its values, as TOML text, coarse to fine.
#[derive(Debug, Clone, PartialEq)]
pub struct Varied {
    pub key: String,
    pub values: Vec<String>,
}

/// Parses `KEY=V1,V2,...`.
pub fn parse_vary(arg: &str) -> Result<Varied, StudyError> {
    let bad = |message: String| StudyError::BadVary {
        arg: arg.to_string(),
        message,
    };
    let (key, list) = arg.split_once('=').ok_or_else(|| {
        bad("expected KEY=V1,V2,..., e.g. --vary dem.auto_fraction=0.2,0.1,0.05".into())
    })?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
        return Err(bad(format!(
            "`{key}` is not a dotted key path (e.g. dem.auto_fraction or fluid.cells)"
        )));
    }
    let values = split_values(list).map_err(bad)?;
    Ok(Varied {
        key: key.to_string(),
        values,
    })
}

/// Splits a list of TOML values at the commas outside brackets, braces and strings:
/// `[5,5,15],[5,5,30]` is two values.
pub fn split_values(list: &str) -> Result<Vec<String>, String> {
    if list.trim().is_empty() {
        return Err("the value list is empty: give one or more values, coarse to fine".into());
    }
    let mut values = Vec::new();
    let mut depth = 0i32;
    let mut quote: Option<char> = None;
    let mut escaped = false;
    let mut start = 0;
    for (i, ch) in list.char_indices() {
        if let Some(q) = quote {
            if escaped {
                escaped = false;
            } else if ch == '\\' && q == '"' {
                escaped = true;
            } else if ch == q {
                quote = None;
            }
            continue;
        }
        match ch {
            '"' | '\'' => quote = Some(ch),
            '[' | '{' => depth += 1,
            ']' | '}' => {
                depth -= 1;
                if depth < 0 {
                    return Err(format!("unbalanced `{ch}` at character {}", i + 1));
                }
            }
            ',' if depth == 0 => {
                values.push(list[start..i].trim().to_string());
                start = i + 1;
            }
            _ => {}
        }
    }
    if quote.is_some() {
        return Err("a string is not closed".into());
    }
    if depth != 0 {
        return Err("a `[` or `{` is not closed".into());
    }
    values.push(list[start..].trim().to_string());
    if let Some(i) = values.iter().position(String::is_empty) {
        return Err(format!(
            "value {} of the list is empty (two commas in a row, or one at an end)",
            i + 1
        ));
    }
    Ok(values)
}

/// The Cartesian product of the varied values, the first key outermost: the last setting
/// holds the last value of every key.
pub fn cartesian(varied: &[Varied]) -> Vec<Vec<(String, String)>> {
    let mut settings: Vec<Vec<(String, String)>> = vec![Vec::new()];
    for v in varied {
        settings = settings
            .into_iter()
            .flat_map(|s| {
                v.values.iter().map(move |value| {
                    let mut next = s.clone();
                    next.push((v.key.clone(), value.clone()));
                    next
                })
            })
            .collect();
    }
    settings
}

/// A setting as the report names it: `key=value, key=value`.
pub fn label(setting: &[(String, String)]) -> String {
    setting
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The particle side a `backend.particles` value names, bare or as a TOML string: `native`
/// or `liggghts` (a study runs no side through files).
pub fn particle_side(value: &str) -> Result<ParticleBackend, String> {
    let word = value.trim().trim_matches('"');
    match word.parse::<ParticleBackend>() {
        Ok(side @ (ParticleBackend::Native | ParticleBackend::Liggghts)) => Ok(side),
        _ => Err(format!(
            "`{word}` is not a particle side a study can run: valid are native, liggghts"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_split_outside_brackets_braces_and_strings() {
        assert_eq!(
            split_values("0.2,0.1, 0.05").unwrap(),
            ["0.2", "0.1", "0.05"]
        );
        assert_eq!(
            split_values("[5,5,15],[5,5,30]").unwrap(),
            ["[5,5,15]", "[5,5,30]"]
        );
        assert_eq!(
            split_values("{a = 1, b = [1,2]},\"x,y\",'p,q'").unwrap(),
            ["{a = 1, b = [1,2]}", "\"x,y\"", "'p,q'"]
        );
        assert_eq!(split_values("ergun").unwrap(), ["ergun"]);
        assert!(split_values("").unwrap_err().contains("empty"));
        assert!(split_values("0.1,,0.2").unwrap_err().contains("value 2"));
        assert!(split_values("[1,2").unwrap_err().contains("not closed"));
        assert!(split_values("1]").unwrap_err().contains("unbalanced"));
    }

    #[test]
    fn vary_needs_a_key_and_values() {
        let v = parse_vary("fluid.cells=[5,5,15],[5,5,30]").unwrap();
        assert_eq!(v.key, "fluid.cells");
        assert_eq!(v.values.len(), 2);
        for bad in [
            "dem.auto_fraction",
            "=0.1",
            "dem..x=1",
            "dem.auto_fraction=",
        ] {
            assert!(parse_vary(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn product_puts_the_first_key_outermost_and_the_finest_last() {
        let varied = [
            Varied {
                key: "a".into(),
                values: vec!["1".into(), "2".into()],
            },
            Varied {
                key: "b".into(),
                values: vec!["x".into(), "y".into(), "z".into()],
            },
        ];
        let s = cartesian(&varied);
        assert_eq!(s.len(), 6);
        assert_eq!(label(&s[0]), "a=1, b=x");
        assert_eq!(label(&s[1]), "a=1, b=y");
        assert_eq!(label(&s[5]), "a=2, b=z");
    }
}
