//! What the text formats (OBJ, OFF, ASCII STL, MEDIT) share: decoding, lines, tokens, numbers.
//!
//! Text stays bytes: a Latin-1 comment or material name must not stop a file from loading, and
//! only the tokens we parse (numbers, keywords) need to be ASCII.

use std::borrow::Cow;

/// The file's text as bytes: a UTF-8 BOM is stripped, UTF-16 (LE or BE, with BOM) is decoded to
/// UTF-8 (some Windows exporters write it).
pub(crate) fn decode(bytes: &[u8]) -> Result<Cow<'_, [u8]>, String> {
    let (rest, big_endian) = match bytes {
        [0xEF, 0xBB, 0xBF, rest @ ..] => return Ok(Cow::Borrowed(rest)),
        [0xFF, 0xFE, rest @ ..] => (rest, false),
        [0xFE, 0xFF, rest @ ..] => (rest, true),
        _ => return Ok(Cow::Borrowed(bytes)),
    };
    if !rest.len().is_multiple_of(2) {
        return Err("the UTF-16 text ends in the middle of a character (truncated file?)".into());
    }
    let units = rest.chunks_exact(2).map(|pair| {
        let pair = [pair[0], pair[1]];
        if big_endian {
            u16::from_be_bytes(pair)
        } else {
            u16::from_le_bytes(pair)
        }
    });
    let text: String = char::decode_utf16(units).map(|c| c.unwrap_or(char::REPLACEMENT_CHARACTER)).collect();
    Ok(Cow::Owned(text.into_bytes()))
}

/// Lines numbered from 1, without their line ending. `\n` and `\r\n` end lines; a file with no
/// `\n` at all but with `\r` (classic Mac OS) is split on `\r`. A lone `\r` elsewhere is
/// whitespace.
pub(crate) fn lines(text: &[u8]) -> impl Iterator<Item = (usize, &[u8])> {
    let separator = if !text.contains(&b'\n') && text.contains(&b'\r') { b'\r' } else { b'\n' };
    text.split(move |&b| b == separator).enumerate().map(|(i, line)| (i + 1, line))
}

/// The line up to its first `#` (all our text formats use `#` comments).
pub(crate) fn strip_comment(line: &[u8]) -> &[u8] {
    match line.iter().position(|&b| b == b'#') {
        Some(at) => &line[..at],
        None => line,
    }
}

/// Whitespace-separated tokens.
pub(crate) fn tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|b| b.is_ascii_whitespace()).filter(|t| !t.is_empty())
}

/// A token for messages: lossy UTF-8, cut short if long (fuzzed input can have huge tokens).
pub(crate) fn show(token: &[u8]) -> String {
    const MAX: usize = 40;
    let text = String::from_utf8_lossy(token.get(..MAX).unwrap_or(token)).into_owned();
    if token.len() > MAX {
        format!("{text}...")
    } else {
        text
    }
}

/// A finite real number ("1e-3", "+1.0", ".5", "1.", "-0" are all fine).
pub(crate) fn real(token: &[u8]) -> Result<f64, String> {
    let value: Option<f64> = std::str::from_utf8(token).ok().and_then(|s| s.parse().ok());
    match value {
        Some(v) if v.is_finite() => Ok(v),
        Some(_) => Err(format!("'{}' is not a finite number", show(token))),
        None => Err(format!("'{}' is not a number", show(token))),
    }
}

/// A non-negative integer (a count or an index).
pub(crate) fn count(token: &[u8], what: &str) -> Result<usize, String> {
    std::str::from_utf8(token)
        .ok()
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| format!("{what} '{}' is not a non-negative integer", show(token)))
}

/// "1 vertex", "3 vertices": messages read better with the right plural.
pub(crate) fn plural(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn utf16(text: &str, big_endian: bool) -> Vec<u8> {
        let mut bytes = if big_endian { vec![0xFE, 0xFF] } else { vec![0xFF, 0xFE] };
        for unit in text.encode_utf16() {
            bytes.extend(if big_endian { unit.to_be_bytes() } else { unit.to_le_bytes() });
        }
        bytes
    }

    #[test]
    fn decodes_boms() {
        assert_eq!(&*decode(b"\xEF\xBB\xBFv 1").unwrap(), b"v 1");
        assert_eq!(&*decode(&utf16("v 1 é", false)).unwrap(), "v 1 é".as_bytes());
        assert_eq!(&*decode(&utf16("v 1 é", true)).unwrap(), "v 1 é".as_bytes());
        assert_eq!(&*decode(b"plain \xE9").unwrap(), b"plain \xE9");
        assert!(decode(&[0xFF, 0xFE, b'v']).unwrap_err().contains("truncated"));
        // A lone surrogate becomes U+FFFD rather than an error.
        assert_eq!(&*decode(&[0xFF, 0xFE, 0x00, 0xD8]).unwrap(), "\u{FFFD}".as_bytes());
    }

    #[test]
    fn splits_lines() {
        let got: Vec<_> = lines(b"a\r\nb\n\nc").collect();
        assert_eq!(got, vec![(1, &b"a\r"[..]), (2, b"b"), (3, b""), (4, b"c")]);
        let mac: Vec<_> = lines(b"a\rb").collect();
        assert_eq!(mac, vec![(1, &b"a"[..]), (2, b"b")]);
    }

    #[test]
    fn numbers() {
        for (text, value) in [("1e-3", 1e-3), ("+1.0", 1.0), (".5", 0.5), ("1.", 1.0), ("2.e1", 20.0)] {
            assert_eq!(real(text.as_bytes()).unwrap(), value, "{text}");
        }
        assert!(real(b"-0").unwrap().is_sign_negative());
        assert_eq!(real(b"3.1+e2").unwrap_err(), "'3.1+e2' is not a number");
        assert_eq!(real(b"nan").unwrap_err(), "'nan' is not a finite number");
        assert_eq!(real(b"1e999").unwrap_err(), "'1e999' is not a finite number");
        assert!(real(&[b'9'; 100]).is_ok());
        assert!(show(&[b'x'; 100]).ends_with("..."));
        assert_eq!(count(b"12", "count").unwrap(), 12);
        assert!(count(b"-1", "count").is_err());
        assert_eq!(plural(1, "vertex", "vertices"), "1 vertex");
        assert_eq!(plural(2, "vertex", "vertices"), "2 vertices");
    }
}
