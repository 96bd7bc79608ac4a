//! The XML side of COLLADA: reading the document, element paths for messages, children and
//! inputs by name, numbers and indices from element text, row-major matrices, `<source>` arrays
//! and the map from ids to elements that every `url` goes through. Knows no COLLADA element
//! beyond the root, `<source>` and `<input>`.

use crate::import::{Fault, Result};
use glam::Mat4;
use roxmltree::{Document, Node as X};
use std::collections::HashMap;

/// Parses `bytes` as an XML document whose root is `<COLLADA>`; no DTD, and a bound on nodes.
pub(super) fn document(bytes: &[u8]) -> Result<Document<'_>> {
    let text =
        std::str::from_utf8(bytes).map_err(|e| Fault::whole(format!("not UTF-8 XML: {e}")))?;
    let options = roxmltree::ParsingOptions {
        allow_dtd: false,
        nodes_limit: 50_000_000,
        ..roxmltree::ParsingOptions::default()
    };
    let doc = Document::parse_with_options(text, options)
        .map_err(|e| Fault::whole(format!("not well-formed XML: {e}")))?;
    let root = doc.root_element();
    if !root.has_tag_name("COLLADA") {
        return Err(Fault::whole(format!(
            "not a COLLADA file: the root element is <{}>",
            root.tag_name().name()
        )));
    }
    Ok(doc)
}

/// Where an element is, for messages: its path of tag names and ids.
pub(super) fn place(n: X) -> String {
    let mut parts: Vec<String> = n
        .ancestors()
        .filter(|a| a.is_element())
        .map(|a| match a.attribute("id") {
            Some(id) => format!("{}[@id='{id}']", a.tag_name().name()),
            None => a.tag_name().name().to_string(),
        })
        .collect();
    parts.reverse();
    // The COLLADA root says nothing.
    parts.into_iter().skip(1).collect::<Vec<_>>().join("/")
}

/// `problem` at the element `n`.
pub(super) fn fault(n: X, problem: impl std::fmt::Display) -> Fault {
    Fault::new(place(n), problem)
}

/// The first child element of `n` named `tag`.
pub(super) fn child<'a, 'i>(n: X<'a, 'i>, tag: &str) -> Option<X<'a, 'i>> {
    n.children().find(|c| c.has_tag_name(tag))
}

/// The child elements of `n` named `tag`.
pub(super) fn children<'a, 'i: 'a>(
    n: X<'a, 'i>,
    tag: &'a str,
) -> impl Iterator<Item = X<'a, 'i>> + 'a {
    n.children().filter(move |c| c.has_tag_name(tag))
}

/// The `<input>` of `parent` with `semantic`.
pub(super) fn input<'a, 'i>(parent: X<'a, 'i>, semantic: &str) -> Option<X<'a, 'i>> {
    parent
        .children()
        .find(|i| i.has_tag_name("input") && i.attribute("semantic") == Some(semantic))
}

/// Inputs read one index each at their offsets: how many indices a corner takes.
pub(super) fn input_stride(inputs: &[X]) -> Result<usize> {
    let mut stride = 1;
    for i in inputs {
        if let Some(o) = i.attribute("offset") {
            match o.parse::<usize>() {
                Ok(o) if o < 64 => stride = stride.max(o + 1),
                _ => return Err(fault(*i, format!("offset '{o}' is not below 64"))),
            }
        }
    }
    Ok(stride)
}

/// The first child element of `n` named `tag`, which must be there.
pub(super) fn need<'a, 'i>(n: X<'a, 'i>, tag: &str) -> Result<X<'a, 'i>> {
    child(n, tag).ok_or_else(|| fault(n, format!("has no <{tag}>")))
}

/// The attribute `name` of `n`, which must be there.
pub(super) fn attribute<'a>(n: X<'a, '_>, name: &str) -> Result<&'a str> {
    n.attribute(name)
        .ok_or_else(|| fault(n, format!("has no '{name}' attribute")))
}

/// The finite numbers of `n`'s text.
pub(super) fn floats(n: X) -> Result<Vec<f32>> {
    let text = n.text().unwrap_or("");
    text.split_ascii_whitespace()
        .map(|w| {
            w.parse::<f32>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| fault(n, format!("'{w}' is not a finite number")))
        })
        .collect()
}

/// The unsigned indices of `n`'s text.
pub(super) fn uints(n: X) -> Result<Vec<u32>> {
    let text = n.text().unwrap_or("");
    text.split_ascii_whitespace()
        .map(|w| {
            w.parse::<u32>()
                .map_err(|_| fault(n, format!("'{w}' is not an index")))
        })
        .collect()
}

/// COLLADA matrices are written row by row.
pub(super) fn matrix(values: &[f32]) -> Mat4 {
    Mat4::from_cols_slice(values).transpose()
}

/// A `<source>`: its array and the accessor's stride and count.
pub(super) struct Source<'a, 'i> {
    /// The `<source>` element, for messages.
    pub node: X<'a, 'i>,
    /// Its `float_array`, if that is what it holds.
    pub floats: Vec<f32>,
    /// Its `Name_array` or `IDREF_array`, if that is what it holds.
    pub names: Vec<String>,
    /// Values per element (at least 1).
    pub stride: usize,
    /// Elements, each `stride` values; the array holds at least `count × stride`.
    pub count: usize,
}

impl Source<'_, '_> {
    /// Element `i`: its `stride` numbers.
    pub(super) fn float_item(&self, i: usize) -> Result<&[f32]> {
        let start = i * self.stride;
        self.floats
            .get(start..start + self.stride)
            .filter(|_| i < self.count)
            .ok_or_else(|| fault(self.node, format!("no element {i} (it has {})", self.count)))
    }

    /// The first `count × stride` numbers, which must be there.
    pub(super) fn numbers(&self) -> Result<&[f32]> {
        self.floats
            .get(..self.count * self.stride)
            .ok_or_else(|| fault(self.node, "needs a float_array"))
    }
}

/// A COLLADA document's elements by id.
pub(super) struct Collada<'a, 'i> {
    ids: HashMap<&'a str, X<'a, 'i>>,
}

impl<'a, 'i> Collada<'a, 'i> {
    /// Indexes every element under `root` that has an id (the last one wins a duplicate).
    pub(super) fn new(root: X<'a, 'i>) -> Self {
        let mut ids = HashMap::new();
        for n in root.descendants().filter(X::is_element) {
            if let Some(id) = n.attribute("id") {
                ids.insert(id, n);
            }
        }
        Self { ids }
    }

    /// The element with `id`, if there is one.
    pub(super) fn by_id(&self, id: &str) -> Option<X<'a, 'i>> {
        self.ids.get(id).copied()
    }

    /// The element a `url` attribute of `from` names (`#id`), which must be there.
    pub(super) fn by_url(&self, from: X<'a, 'i>, url: &str) -> Result<X<'a, 'i>> {
        let id = url.strip_prefix('#').unwrap_or(url);
        self.by_id(id)
            .ok_or_else(|| fault(from, format!("'{url}' names no element")))
    }

    /// The `<source>` a `url` of `from` names, its accessor checked against its array.
    pub(super) fn source(&self, from: X<'a, 'i>, url: &str) -> Result<Source<'a, 'i>> {
        let node = self.by_url(from, url)?;
        if !node.has_tag_name("source") {
            return Err(fault(from, format!("'{url}' is not a <source>")));
        }
        let technique = need(node, "technique_common")?;
        let accessor = need(technique, "accessor")?;
        let stride = accessor
            .attribute("stride")
            .map_or(Ok(1), |s| s.parse::<usize>())
            .map_err(|_| fault(accessor, "bad stride"))?
            .max(1);
        let count: usize = attribute(accessor, "count")?
            .parse()
            .map_err(|_| fault(accessor, "bad count"))?;
        let (floats, names) = if let Some(a) = child(node, "float_array") {
            (floats(a)?, Vec::new())
        } else if let Some(a) = child(node, "Name_array").or_else(|| child(node, "IDREF_array")) {
            let names: Vec<String> = a
                .text()
                .unwrap_or("")
                .split_ascii_whitespace()
                .map(str::to_string)
                .collect();
            (Vec::new(), names)
        } else {
            return Err(fault(node, "has no float_array, Name_array or IDREF_array"));
        };
        let have = floats.len().max(names.len());
        if count.checked_mul(stride).is_none_or(|n| n > have) {
            return Err(fault(
                accessor,
                format!("{count} elements of {stride} need more than the {have} values there"),
            ));
        }
        Ok(Source {
            node,
            floats,
            names,
            stride,
            count,
        })
    }
}
