//! A small XML element scanner: element names, attributes and byte spans, nothing else.
//!
//! The URDF reader ([`super::urdf_read`]) takes the links and joints from it, with the line of
//! every element for error messages, and the export finds the `<origin>` tags to rewrite while keeping every other byte of the file (comments, transmissions,
//! gazebo tags, meshes) untouched. It skips comments, CDATA, processing instructions and
//! declarations, and checks that tags nest properly.

/// One element of the document.
#[derive(Clone, Debug)]
pub(crate) struct Element {
    /// Tag name, with any namespace prefix (`xacro:macro`).
    pub name: String,
    /// Attributes in source order, values with the five predefined entities decoded.
    pub attrs: Vec<(String, String)>,
    /// Byte offset of the `<` of the start tag.
    pub start: usize,
    /// Byte offset just after the `>` of the start tag.
    pub open_end: usize,
    /// Byte offset just after the `>` of the end tag (`open_end` when self-closing).
    pub end: usize,
    /// Nesting depth (the root element is 0).
    pub depth: usize,
    /// Index of the parent element.
    pub parent: Option<usize>,
    /// Index of this element in the scan.
    pub index: usize,
}

impl Element {
    /// Value of attribute `name`.
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }
}

/// Scans `text` into its elements, in document order. Errors give a byte offset and a message.
pub(crate) fn scan(text: &str) -> Result<Vec<Element>, (usize, String)> {
    let b = text.as_bytes();
    let mut out: Vec<Element> = Vec::new();
    let mut stack: Vec<usize> = Vec::new();
    let mut i = 0;
    let find = |from: usize, pat: &str| text[from..].find(pat).map(|k| from + k);
    while let Some(k) = find(i, "<") {
        i = k;
        let rest = &text[i..];
        if rest.starts_with("<!--") {
            i = find(i + 4, "-->").ok_or((i, "unterminated comment".to_string()))? + 3;
            continue;
        }
        if rest.starts_with("<![CDATA[") {
            i = find(i + 9, "]]>").ok_or((i, "unterminated CDATA section".to_string()))? + 3;
            continue;
        }
        if rest.starts_with("<?") {
            i = find(i + 2, "?>").ok_or((i, "unterminated processing instruction".to_string()))? + 2;
            continue;
        }
        if rest.starts_with("<!") {
            // DOCTYPE or similar declaration (internal subsets are not supported).
            i = find(i + 2, ">").ok_or((i, "unterminated declaration".to_string()))? + 1;
            continue;
        }
        if rest.starts_with("</") {
            let close = find(i, ">").ok_or((i, "unterminated end tag".to_string()))?;
            let name = text[i + 2..close].trim();
            let Some(open) = stack.pop() else {
                return Err((i, format!("end tag </{name}> without a start tag")));
            };
            if out[open].name != name {
                return Err((i, format!("end tag </{name}> does not match <{}>", out[open].name)));
            }
            out[open].end = close + 1;
            i = close + 1;
            continue;
        }
        // Start tag.
        let start = i;
        let mut j = i + 1;
        while j < b.len() && !b[j].is_ascii_whitespace() && b[j] != b'>' && b[j] != b'/' {
            j += 1;
        }
        let name = text[i + 1..j].to_string();
        if name.is_empty() {
            return Err((i, "empty tag name".into()));
        }
        let mut attrs = Vec::new();
        let self_closing;
        loop {
            while j < b.len() && b[j].is_ascii_whitespace() {
                j += 1;
            }
            if j >= b.len() {
                return Err((start, format!("unterminated start tag <{name}>")));
            }
            if b[j] == b'>' {
                self_closing = false;
                j += 1;
                break;
            }
            if b[j] == b'/' {
                if b.get(j + 1) != Some(&b'>') {
                    return Err((j, format!("stray '/' in start tag <{name}>")));
                }
                self_closing = true;
                j += 2;
                break;
            }
            let a0 = j;
            while j < b.len() && !b[j].is_ascii_whitespace() && b[j] != b'=' && b[j] != b'>' && b[j] != b'/' {
                j += 1;
            }
            let key = text[a0..j].to_string();
            while j < b.len() && b[j].is_ascii_whitespace() {
                j += 1;
            }
            if b.get(j) != Some(&b'=') {
                return Err((a0, format!("attribute `{key}` of <{name}> has no value")));
            }
            j += 1;
            while j < b.len() && b[j].is_ascii_whitespace() {
                j += 1;
            }
            let q = match b.get(j) {
                Some(&q @ (b'"' | b'\'')) => q,
                _ => return Err((a0, format!("attribute `{key}` of <{name}> is not quoted"))),
            };
            let v0 = j + 1;
            let v1 = text[v0..].find(q as char).map(|k| v0 + k).ok_or((a0, format!("unterminated value of attribute `{key}`")))?;
            attrs.push((key, decode_entities(&text[v0..v1])));
            j = v1 + 1;
        }
        let idx = out.len();
        out.push(Element {
            name,
            attrs,
            start,
            open_end: j,
            end: j,
            depth: stack.len(),
            parent: stack.last().copied(),
            index: idx,
        });
        if !self_closing {
            stack.push(idx);
        }
        i = j;
    }
    if let Some(&open) = stack.last() {
        return Err((out[open].start, format!("element <{}> is never closed", out[open].name)));
    }
    Ok(out)
}

fn decode_entities(s: &str) -> String {
    if !s.contains('&') {
        return s.to_string();
    }
    s.replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", "\"").replace("&apos;", "'").replace("&amp;", "&")
}

/// Escapes a string for use in a double-quoted attribute value.
pub(crate) fn escape_attr(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scans_nested_elements_and_skips_comments() {
        let t = "<?xml version=\"1.0\"?>\n<!-- <joint name=\"fake\"> -->\n<robot name='r &amp; s'>\n  <joint name=\"j\" type=\"fixed\"><origin xyz=\"1 2 3\"/></joint>\n  <link name=\"a\"/>\n</robot>\n";
        let e = scan(t).unwrap();
        let names: Vec<_> = e.iter().map(|x| x.name.as_str()).collect();
        assert_eq!(names, ["robot", "joint", "origin", "link"]);
        assert_eq!(e[0].attr("name"), Some("r & s"));
        assert_eq!(e[1].depth, 1);
        assert_eq!(e[2].parent, Some(1));
        assert_eq!(&t[e[2].start..e[2].end], "<origin xyz=\"1 2 3\"/>");
        assert!(t[e[1].start..e[1].end].ends_with("</joint>"));
    }

    #[test]
    fn rejects_malformed_xml() {
        assert!(scan("<robot><link></robot>").is_err());
        assert!(scan("<robot name=x/>").is_err());
        assert!(scan("<robot").is_err());
        assert!(scan("<robot><!-- x </robot>").is_err());
    }
}
