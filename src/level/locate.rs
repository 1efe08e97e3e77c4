//! Finds where an item of a level stands in its RON source, so that a semantic error can name
//! the line. Serde forgets positions, so this scans the text: strings and comments are skipped,
//! brackets tracked, and list elements counted at their own depth.

/// Line and column (both from 1) of top-level field `field`, or of element `index` of its list.
pub fn locate(source: &str, field: &str, index: Option<usize>) -> Option<(usize, usize)> {
    let chars: Vec<(usize, usize, char)> = positioned_code_chars(source);
    let mut depth = 0usize;
    let mut i = 0;
    while i < chars.len() {
        let (_, _, c) = chars[i];
        match c {
            '(' | '[' | '{' => depth += 1,
            ')' | ']' | '}' => depth = depth.saturating_sub(1),
            _ if depth == 1 && is_ident_start(c) => {
                let start = i;
                let mut word = String::new();
                while i < chars.len() && is_ident_char(chars[i].2) {
                    word.push(chars[i].2);
                    i += 1;
                }
                let mut j = i;
                while j < chars.len() && chars[j].2.is_whitespace() {
                    j += 1;
                }
                if word == field && j < chars.len() && chars[j].2 == ':' {
                    return match index {
                        None => Some((chars[start].0, chars[start].1)),
                        Some(n) => nth_element(&chars, j + 1, n),
                    };
                }
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    None
}

fn nth_element(chars: &[(usize, usize, char)], from: usize, n: usize) -> Option<(usize, usize)> {
    let mut i = from;
    while i < chars.len() && chars[i].2.is_whitespace() {
        i += 1;
    }
    if i >= chars.len() || chars[i].2 != '[' {
        return None;
    }
    let list_depth = 1;
    let mut depth = 1;
    let mut element = 0;
    let mut expecting = true;
    i += 1;
    while i < chars.len() {
        let (line, col, c) = chars[i];
        if expecting && !c.is_whitespace() && c != ']' {
            if element == n {
                return Some((line, col));
            }
            expecting = false;
        }
        match c {
            '(' | '[' | '{' => depth += 1,
            ')' | ']' | '}' => {
                depth -= 1;
                if depth < list_depth {
                    return None;
                }
            }
            ',' if depth == list_depth => {
                element += 1;
                expecting = true;
            }
            _ => {}
        }
        i += 1;
    }
    None
}

fn is_ident_start(c: char) -> bool {
    c.is_ascii_alphabetic() || c == '_'
}

fn is_ident_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// The characters of `source` outside strings and comments, with line and column.
fn positioned_code_chars(source: &str) -> Vec<(usize, usize, char)> {
    let mut out = Vec::with_capacity(source.len());
    let mut line = 1;
    let mut col = 1;
    let mut chars = source.chars().peekable();
    let mut in_string = false;
    let mut line_comment = false;
    let mut block_comment = false;
    while let Some(c) = chars.next() {
        let here = (line, col);
        if c == '\n' {
            line += 1;
            col = 1;
            line_comment = false;
        } else {
            col += 1;
        }
        if line_comment {
            continue;
        }
        if block_comment {
            if c == '*' && chars.peek() == Some(&'/') {
                chars.next();
                col += 1;
                block_comment = false;
            }
            continue;
        }
        if in_string {
            if c == '\\' {
                chars.next();
                col += 1;
            } else if c == '"' {
                in_string = false;
            }
            continue;
        }
        match c {
            '"' => in_string = true,
            '/' if chars.peek() == Some(&'/') => line_comment = true,
            '/' if chars.peek() == Some(&'*') => {
                chars.next();
                col += 1;
                block_comment = true;
            }
            _ => out.push((here.0, here.1, c)),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::locate;

    const SRC: &str = "// a level\nLevel(\n    name: \"x (y)\",\n    holes: [\n        Hole(centre: (0.1, 0.1), radius: 0.0075),\n        Hole(centre: (0.2, 0.1), radius: 0.0075),\n    ],\n    start: (0.0, 0.0),\n)\n";

    #[test]
    fn finds_fields_and_list_elements() {
        assert_eq!(locate(SRC, "start", None), Some((8, 5)));
        assert_eq!(locate(SRC, "holes", Some(0)), Some((5, 9)));
        assert_eq!(locate(SRC, "holes", Some(1)), Some((6, 9)));
        assert_eq!(locate(SRC, "holes", Some(2)), None);
        assert_eq!(
            locate(SRC, "centre", None),
            None,
            "nested fields are not top-level"
        );
    }
}
