//! Where in a description's text an error lies: the line and the dotted key of a byte
//! offset, and the line of one parameter's entry.

use std::path::Path;

use crate::model::error::{Column, Line, ModelError};

pub(crate) fn desc_err(
    file: &Path,
    line: Option<u32>,
    key: Option<String>,
    message: String,
) -> ModelError {
    ModelError::Description {
        file: file.to_path_buf(),
        line: Line(line),
        column: Column(None),
        key,
        message,
    }
}

/// Byte offset of the line defining `name = …` in the `[parameters]` section.
pub(super) fn parameter_line(text: &str, name: &str) -> Option<usize> {
    let mut in_section = false;
    let mut pos = 0;
    for line in text.split_inclusive('\n') {
        let t = line.trim();
        if t.starts_with('[') {
            in_section = t.trim_start_matches('[').trim_end_matches(']').trim() == "parameters";
        } else if in_section {
            if let Some((k, _)) = t.split_once('=') {
                if k.trim().trim_matches('"') == name {
                    return Some(pos);
                }
            }
        }
        pos += line.len();
    }
    None
}

/// The 1-based line that defines the element `dotted` of a description's text, for
/// keys as the loader names them: `coordinates` (a top-level key), `lagrangian` or
/// `body` (a table header, or a top-level key), `armature.joint1` and `lagrangian.G[2]`
/// (a key in a table, or the line of an inline table `armature = { … }`), `body.bob` and
/// `body.bob.mass` (an entry of an array of tables, found by its `name`, and a key in
/// it), `body[2].name` (the second entry). Only the leading key of a line is read;
/// `None` if no line defines the element.
pub(crate) fn key_line(text: &str, dotted: &str) -> Option<u32> {
    let segs: Vec<&str> = dotted.split('.').collect();
    let (head, index) = match segs[0].split_once('[') {
        Some((h, i)) => (h, i.trim_end_matches(']').parse::<usize>().ok()),
        None => (segs[0], None),
    };
    let field = |s: &str| s.split('[').next().unwrap_or("").to_string();
    // the key without indices: `lagrangian.G[2]` → `lagrangian.G`
    let plain: String = segs.iter().map(|s| field(s)).collect::<Vec<_>>().join(".");
    let unquote = |k: &str| k.trim().trim_matches('"').trim_matches('\'').to_string();
    // the entry of an array of tables being read: its number, name, header line and keys
    struct Entry {
        number: usize,
        name: Option<String>,
        header: u32,
        keys: Vec<(String, u32)>,
    }
    let wanted = |e: &Entry, rest: &[&str]| -> Option<Option<u32>> {
        let (matches, sub) = match index {
            Some(i) => (e.number == i, rest.first()),
            None => (
                rest.first().is_some_and(|n| e.name.as_deref() == Some(*n)),
                rest.get(1),
            ),
        };
        if !matches {
            return None;
        }
        Some(match sub {
            None => Some(e.header),
            Some(k) => {
                let k = field(k);
                e.keys
                    .iter()
                    .find(|(x, _)| *x == k)
                    .map(|(_, l)| *l)
                    .or(Some(e.header))
            }
        })
    };
    let mut section = String::new();
    let mut entry: Option<Entry> = None;
    let mut entries = 0;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        let no = i as u32 + 1;
        if t.starts_with('[') {
            if let Some(e) = entry.take() {
                if let Some(found) = wanted(&e, &segs[1..]) {
                    return found;
                }
            }
            let array = t.starts_with("[[");
            section = unquote(t.trim_start_matches('[').split(']').next().unwrap_or(""));
            if section == plain {
                return Some(no);
            }
            if section == head && array {
                entries += 1;
                entry = Some(Entry {
                    number: entries,
                    name: None,
                    header: no,
                    keys: Vec::new(),
                });
            }
            continue;
        }
        let Some((k, v)) = t.split_once('=') else {
            continue;
        };
        let k = unquote(k);
        if let Some(e) = entry.as_mut() {
            if k == "name" {
                e.name = Some(unquote(v.split('#').next().unwrap_or("")));
            }
            e.keys.push((k, no));
            continue;
        }
        // a key of a table: its full dotted name, or the inline table holding it
        let full = if section.is_empty() {
            k
        } else {
            format!("{section}.{k}")
        };
        if full == plain || plain.starts_with(&format!("{full}.")) {
            return Some(no);
        }
    }
    entry.and_then(|e| wanted(&e, &segs[1..]).flatten())
}

/// The 1-based column, in characters, of byte `pos` on its line.
pub(crate) fn column_of(text: &str, pos: usize) -> u32 {
    let pos = pos.min(text.len());
    let before = text.get(..pos).unwrap_or("");
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    before[start..].chars().count() as u32 + 1
}

/// The byte offset of the outermost array `[` or inline table `{` that is still open at
/// byte `pos` of a TOML text (strings, comments and table headers skipped): where an
/// unterminated array began, though the parser notices it only later.
pub(super) fn unclosed_bracket(text: &str, pos: usize) -> Option<usize> {
    let mut open: Vec<usize> = Vec::new();
    let mut chars = text.get(..pos.min(text.len()))?.char_indices().peekable();
    let mut line_start = true;
    while let Some((i, c)) = chars.next() {
        match c {
            '\n' => {
                line_start = true;
                continue;
            }
            '#' => while chars.next_if(|&(_, c)| c != '\n').is_some() {},
            '"' | '\'' => {
                let mut escaped = false;
                while let Some((_, d)) = chars.next_if(|&(_, d)| d != '\n') {
                    if d == c && !escaped {
                        break;
                    }
                    escaped = c == '"' && d == '\\' && !escaped;
                }
            }
            '[' if line_start && open.is_empty() => {
                // a table header: skip to the end of the line
                while chars.next_if(|&(_, c)| c != '\n').is_some() {}
            }
            '[' | '{' => open.push(i),
            ']' | '}' => {
                open.pop();
            }
            _ => {}
        }
        if !c.is_whitespace() {
            line_start = false;
        }
    }
    open.first().copied()
}

/// Line (1-based) and dotted key at byte `pos` of a TOML text.
pub(crate) fn locate(text: &str, pos: usize) -> (u32, Option<String>) {
    let pos = pos.min(text.len());
    let before = text.get(..pos).unwrap_or("");
    let line_no = before.matches('\n').count() as u32 + 1;
    let line_start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
    let line_end = text[line_start..]
        .find('\n')
        .map(|i| line_start + i)
        .unwrap_or(text.len());
    let line = text.get(line_start..line_end).unwrap_or("").trim();
    let header = |l: &str| -> Option<String> {
        let l = l.trim();
        if l.starts_with('[') {
            let inner = l.trim_start_matches('[');
            let inner = inner.split(']').next().unwrap_or("");
            Some(inner.trim().to_string())
        } else {
            None
        }
    };
    if let Some(h) = header(line) {
        return (line_no, Some(h));
    }
    let key = line
        .split_once('=')
        .map(|(k, _)| k.trim().trim_matches('"').to_string())
        .filter(|k| !k.is_empty());
    let section = text[..line_start]
        .lines()
        .rev()
        .find_map(|l| header(l.split('#').next().unwrap_or("")));
    let full = match (section, key) {
        (Some(s), Some(k)) => Some(format!("{s}.{k}")),
        (None, Some(k)) => Some(k),
        (Some(s), None) => Some(s),
        (None, None) => None,
    };
    (line_no, full)
}

#[cfg(test)]
mod tests {
    use super::key_line;

    #[test]
    fn unterminated_arrays_are_found_where_they_open() {
        use super::{column_of, unclosed_bracket};
        let text =
            "name = \"x\" # [\ncoordinates = [\n  { name = \"a]\" },\n\n[lagrangian]\nT = \"1\"\n";
        let stop = text.find("[lagrangian]").unwrap();
        let open = unclosed_bracket(text, stop).unwrap();
        assert_eq!(open, text.find("= [").unwrap() + 2);
        assert_eq!(column_of(text, open), 15);
        let closed = "a = [1, [2]]\n[t]\nb = { c = [3] }\n";
        assert_eq!(unclosed_bracket(closed, closed.len()), None);
    }

    #[test]
    fn key_lines() {
        let text = "name = \"p\"\ncoordinates = [{ name = \"x\" }]\narmature = { j = 1.0 }\n\
                    [lagrangian]\nT = \"1\"\nG = [\"x\", \"1\"]\n\n[[body]]\nmass = \"m\"\n\
                    name = \"a\"\n[[body]]\nname = \"b\"\nposition = [\"0\", \"0\", \"0\"]\n\
                    [locked]\n\"joint 2\" = 0.5\n[controller]\nrobust = true\n\
                    [controller.nftsm]\ngamma1 = 2.0\n";
        let cases = [
            ("name", Some(1)),
            ("coordinates", Some(2)),
            ("armature.j", Some(3)),
            ("lagrangian", Some(4)),
            ("lagrangian.T", Some(5)),
            ("lagrangian.G[2]", Some(6)),
            ("body", Some(8)),
            ("body.a", Some(8)),
            ("body.a.mass", Some(9)),
            ("body.b.position[3]", Some(13)),
            ("body.b.mass", Some(11)),
            ("body[2].name", Some(12)),
            ("locked.joint 2", Some(15)),
            ("controller.nftsm.gamma1", Some(19)),
            ("controller.nftsm", Some(18)),
            ("controller.robust", Some(17)),
            ("lagrangian.V", None),
            ("body.c", None),
            ("frame", None),
        ];
        for (key, line) in cases {
            assert_eq!(key_line(text, key), line, "{key}");
        }
    }
}
