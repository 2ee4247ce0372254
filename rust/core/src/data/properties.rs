//! Java `.properties` files, as Sweet Home 3D writes its furniture catalogs: ISO-8859-1 text,
//! `key=value` (or `key: value`, `key value`), `#`/`!` comments, `\uXXXX` escapes and lines
//! continued by a trailing backslash.

use std::collections::HashMap;

pub fn parse(bytes: &[u8]) -> HashMap<String, String> {
    // ISO-8859-1: every byte is the code point of the same value.
    let text: String = bytes.iter().map(|&b| b as char).collect();
    let mut map = HashMap::new();
    let mut logical = String::new();
    for line in text.lines() {
        // Leading whitespace goes, on continuation lines too.
        let line = line.trim_start();
        if logical.is_empty() && (line.is_empty() || line.starts_with('#') || line.starts_with('!')) {
            continue;
        }
        if ends_with_continuation(line) {
            logical.push_str(&line[..line.len() - 1]);
            continue;
        }
        logical.push_str(line);
        let (key, value) = split_entry(&logical);
        map.insert(key, value);
        logical.clear();
    }
    if !logical.is_empty() {
        let (key, value) = split_entry(&logical);
        map.insert(key, value);
    }
    map
}

/// An odd number of trailing backslashes continues the line (`\\` is an escaped backslash).
fn ends_with_continuation(line: &str) -> bool {
    line.chars().rev().take_while(|&c| c == '\\').count() % 2 == 1
}

fn split_entry(line: &str) -> (String, String) {
    let chars: Vec<char> = line.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        match chars[i] {
            '\\' => i += 2,
            '=' | ':' | ' ' | '\t' | '\x0c' => break,
            _ => i += 1,
        }
    }
    let key = unescape(&chars[..i.min(chars.len())]);
    // Skip the separator: whitespace, then at most one '=' or ':', then whitespace.
    let mut j = i;
    while j < chars.len() && matches!(chars[j], ' ' | '\t' | '\x0c') {
        j += 1;
    }
    if j < chars.len() && matches!(chars[j], '=' | ':') {
        j += 1;
    }
    while j < chars.len() && matches!(chars[j], ' ' | '\t' | '\x0c') {
        j += 1;
    }
    (key, unescape(&chars[j.min(chars.len())..]))
}

fn unescape(chars: &[char]) -> String {
    let mut out = String::with_capacity(chars.len());
    let mut i = 0;
    while i < chars.len() {
        if chars[i] != '\\' || i + 1 == chars.len() {
            out.push(chars[i]);
            i += 1;
            continue;
        }
        let c = chars[i + 1];
        i += 2;
        match c {
            't' => out.push('\t'),
            'n' => out.push('\n'),
            'r' => out.push('\r'),
            'f' => out.push('\x0c'),
            'u' => {
                let hex: String = chars[i..(i + 4).min(chars.len())].iter().collect();
                match u32::from_str_radix(&hex, 16).ok().filter(|_| hex.len() == 4).and_then(char::from_u32) {
                    Some(decoded) => {
                        out.push(decoded);
                        i += 4;
                    }
                    // A malformed escape is kept as written rather than failing the catalog.
                    None => out.push_str("\\u"),
                }
            }
            other => out.push(other),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_comments_escapes_and_continuations() {
        let text = b"# comment\n! also\nname#1=Chair\ncreator#1 = Kator Legaz\nkey:value\nspaced value\n\
                     license=Copyright \xa9 2008\nescaped=caf\\u00e9 a\\=b\nlong=one \\\n    two\nempty=\n";
        let map = parse(text);
        assert_eq!(map["name#1"], "Chair");
        assert_eq!(map["creator#1"], "Kator Legaz");
        assert_eq!(map["key"], "value");
        assert_eq!(map["spaced"], "value");
        assert_eq!(map["license"], "Copyright \u{a9} 2008");
        assert_eq!(map["escaped"], "caf\u{e9} a=b");
        assert_eq!(map["long"], "one two");
        assert_eq!(map["empty"], "");
        assert_eq!(map.len(), 8);
    }
}
