//! A TOML document read key by key, every key and value with its place in the file, so
//! that every error names the file, the line and the key (`file:line: key: message`), and
//! quantities can be written in any of the units the format allows (`speed_m_per_s` or
//! `speed_mm_per_s`), exactly one of them.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::fmt;
use std::ops::Range;

use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use toml::Spanned;

use crate::error::{KeyPlaces, Place, Reason, TaskError, TaskWarning};

/// A TOML value with the spans of every nested key and value.
#[derive(Debug, Clone)]
pub(crate) enum Node {
    Str(String),
    Int(i64),
    Float(f64),
    Bool(bool),
    Array(Vec<Spanned<Node>>),
    Table(BTreeMap<Spanned<String>, Spanned<Node>>),
}

impl<'de> serde::Deserialize<'de> for Node {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Node;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a TOML value")
            }
            fn visit_bool<E>(self, v: bool) -> Result<Node, E> {
                Ok(Node::Bool(v))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Node, E> {
                Ok(Node::Int(v))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Node, E> {
                i64::try_from(v)
                    .map(Node::Int)
                    .map_err(|_| E::custom("integer out of range"))
            }
            fn visit_f64<E>(self, v: f64) -> Result<Node, E> {
                Ok(Node::Float(v))
            }
            fn visit_str<E>(self, v: &str) -> Result<Node, E> {
                Ok(Node::Str(v.to_string()))
            }
            fn visit_string<E>(self, v: String) -> Result<Node, E> {
                Ok(Node::Str(v))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut a: A) -> Result<Node, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = a.next_element::<Spanned<Node>>()? {
                    v.push(x);
                }
                Ok(Node::Array(v))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<Node, A::Error> {
                let mut m = BTreeMap::new();
                while let Some(k) = a.next_key::<Spanned<String>>()? {
                    let v = a.next_value::<Spanned<Node>>()?;
                    m.insert(k, v);
                }
                Ok(Node::Table(m))
            }
        }
        d.deserialize_any(V)
    }
}

/// The document: its text (for line numbers), where the error messages say it is, the
/// warnings its reading collects and the places of the keys it reads.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Doc<'a> {
    pub text: &'a str,
    pub file: &'a str,
    pub warnings: &'a RefCell<Vec<TaskWarning>>,
    pub places: &'a RefCell<KeyPlaces>,
}

impl<'a> Doc<'a> {
    /// Parses `text` into its root table.
    pub fn parse(self) -> Result<Tbl<'a>, TaskError> {
        let root: Spanned<Node> = toml::from_str(self.text).map_err(|e| TaskError::Syntax {
            at: Box::new(match e.span() {
                Some(s) => Place::in_text(self.file, self.text, s, ""),
                None => self.file_place(),
            }),
            message: e.message().trim().to_string(),
        })?;
        let span = root.span();
        match root.into_inner() {
            Node::Table(m) => Ok(Tbl {
                doc: self,
                path: String::new(),
                span,
                map: m,
                used: Vec::new(),
            }),
            _ => Err(TaskError::Syntax {
                at: Box::new(self.file_place()),
                message: "not a TOML table".into(),
            }),
        }
    }

    /// The file itself, as a place.
    fn file_place(&self) -> Place {
        Place {
            file: self.file.to_string(),
            ..Place::default()
        }
    }

    /// The place of `span`, about `key` (with its table path).
    pub fn place(&self, span: &Range<usize>, key: &str) -> Place {
        Place::in_text(self.file, self.text, span.clone(), key)
    }

    /// An error at `span` about `key`.
    pub fn invalid(
        &self,
        span: &Range<usize>,
        key: &str,
        reason: Reason,
        msg: impl fmt::Display,
    ) -> TaskError {
        TaskError::Invalid {
            at: Box::new(self.place(span, key)),
            reason,
            message: msg.to_string(),
        }
    }

    /// Notes a warning at `span` about `key` (`full`: with its table path).
    pub fn warn(&self, span: &Range<usize>, key: &str, full: &str, msg: String) {
        self.warnings.borrow_mut().push(TaskWarning {
            at: self.place(span, full),
            key: key.to_string(),
            message: msg,
        });
    }
}

/// A physical quantity a key may carry, with the unit suffixes the format accepts and
/// their factors to SI.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Quantity<'q> {
    /// `(suffix, factor to SI)`; the first is the SI unit.
    pub units: &'q [(&'static str, f64)],
}

const LBF: f64 = fmc_math::units::N_PER_LBF;

/// N; lbf.
pub(crate) const FORCE: Quantity<'static> = Quantity {
    units: &[("n", 1.0), ("lbf", LBF)],
};
/// N·m; lbf·in.
pub(crate) const MOMENT: Quantity<'static> = Quantity {
    units: &[("nm", 1.0), ("lbf_in", LBF * 0.0254)],
};
/// m; mm.
pub(crate) const LENGTH: Quantity<'static> = Quantity {
    units: &[("m", 1.0), ("mm", 1e-3)],
};
/// m/s; mm/s.
pub(crate) const SPEED: Quantity<'static> = Quantity {
    units: &[("m_per_s", 1.0), ("mm_per_s", 1e-3)],
};
/// rad; deg.
pub(crate) const ANGLE: Quantity<'static> = Quantity {
    units: &[("rad", 1.0), ("deg", core::f64::consts::PI / 180.0)],
};
/// rad/s; deg/s.
pub(crate) const ANGULAR_SPEED: Quantity<'static> = Quantity {
    units: &[
        ("rad_per_s", 1.0),
        ("deg_per_s", core::f64::consts::PI / 180.0),
    ],
};
/// s.
pub(crate) const TIME: Quantity<'static> = Quantity {
    units: &[("s", 1.0)],
};
/// Hz.
pub(crate) const RATE: Quantity<'static> = Quantity {
    units: &[("hz", 1.0)],
};
/// No unit (a bare key).
pub(crate) const NONE: Quantity<'static> = Quantity {
    units: &[("", 1.0)],
};

/// One table of the document, read key by key; [`Tbl::finish`] refuses keys nobody read.
#[derive(Debug)]
pub(crate) struct Tbl<'a> {
    pub doc: Doc<'a>,
    /// Dotted path of the table (`phase[2].axes`), for messages.
    pub path: String,
    pub span: Range<usize>,
    map: BTreeMap<Spanned<String>, Spanned<Node>>,
    used: Vec<String>,
}

/// A number read from a key: its SI value, the key as written and its span.
#[derive(Debug, Clone)]
pub(crate) struct Read<T> {
    pub value: T,
    pub key: String,
    pub span: Range<usize>,
}

impl<'a> Tbl<'a> {
    fn full(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.path)
        }
    }

    /// An error about `key` (written without the table path) at `span`.
    pub fn err(
        &self,
        span: &Range<usize>,
        key: &str,
        reason: Reason,
        msg: impl fmt::Display,
    ) -> TaskError {
        self.doc.invalid(span, &self.full(key), reason, msg)
    }

    /// An error about the table itself.
    pub fn err_here(&self, reason: Reason, msg: impl fmt::Display) -> TaskError {
        self.doc.invalid(&self.span, &self.path, reason, msg)
    }

    /// A warning about `key` (written without the table path) at `span`.
    pub fn warn(&self, span: &Range<usize>, key: &str, msg: String) {
        self.doc.warn(span, key, &self.full(key), msg);
    }

    /// Warns when `key` is `base` itself in a quantity that has unit suffixes: a bare key
    /// read in a unit the key does not name (the chapter-4 fixtures' `value = 5.0`, lbf).
    fn note_bare(&self, base: &str, key: &str, q: Quantity<'_>, span: &Range<usize>) {
        if key != base || q.units.len() < 2 {
            return;
        }
        let Some(&(_, factor)) = q.units.iter().find(|(s, _)| s.is_empty()) else {
            return;
        };
        let Some(&(unit, _)) = q.units.iter().find(|(s, f)| !s.is_empty() && *f == factor) else {
            return;
        };
        let si = q.units[0].0;
        let also = if si == unit || si.is_empty() {
            String::new()
        } else {
            format!(", or `{base}_{si}` in SI")
        };
        self.warn(
            span,
            key,
            format!("`{key}` has no unit in its name and is read in {unit}: spell it `{base}_{unit}`{also}"),
        );
    }

    /// Whether `key` is present (without marking it read).
    pub fn has(&self, key: &str) -> bool {
        self.map.keys().any(|k| k.get_ref() == key)
    }

    /// The value of `key`, marked read, its key's place noted for [`KeyPlaces`].
    fn take(&mut self, key: &str) -> Option<(Range<usize>, Node)> {
        let (k, v) = self.map.iter().find(|(k, _)| k.get_ref() == key)?;
        let out = (v.span(), v.get_ref().clone());
        if !self.used.iter().any(|u| u == key) {
            let at = self.doc.place(&k.span(), &self.full(key));
            self.doc.places.borrow_mut().push(&self.path, key, at);
            self.used.push(key.to_string());
        }
        Some(out)
    }

    /// A nested table.
    pub fn table(&mut self, key: &str) -> Result<Option<Tbl<'a>>, TaskError> {
        let Some((span, node)) = self.take(key) else {
            return Ok(None);
        };
        match node {
            Node::Table(m) => Ok(Some(Tbl {
                doc: self.doc,
                path: self.full(key),
                span,
                map: m,
                used: Vec::new(),
            })),
            _ => Err(self.err(&span, key, Reason::WrongType, "must be a table")),
        }
    }

    /// An array of tables (`[[key]]`).
    pub fn tables(&mut self, key: &str) -> Result<Vec<Tbl<'a>>, TaskError> {
        let Some((span, node)) = self.take(key) else {
            return Ok(Vec::new());
        };
        let Node::Array(items) = node else {
            return Err(self.err(
                &span,
                key,
                Reason::WrongType,
                "must be an array of tables ([[...]])",
            ));
        };
        let mut out = Vec::new();
        for (i, it) in items.into_iter().enumerate() {
            let s = it.span();
            match it.into_inner() {
                Node::Table(m) => out.push(Tbl {
                    doc: self.doc,
                    path: format!("{}[{}]", self.full(key), i + 1),
                    span: s,
                    map: m,
                    used: Vec::new(),
                }),
                _ => {
                    return Err(self.err(
                        &s,
                        key,
                        Reason::WrongType,
                        "must be an array of tables ([[...]])",
                    ));
                }
            }
        }
        Ok(out)
    }

    /// A string.
    pub fn string(&mut self, key: &str) -> Result<Option<Read<String>>, TaskError> {
        match self.take(key) {
            None => Ok(None),
            Some((span, Node::Str(s))) => Ok(Some(Read {
                value: s,
                key: key.to_string(),
                span,
            })),
            Some((span, _)) => Err(self.err(&span, key, Reason::WrongType, "must be a string")),
        }
    }

    /// A required string.
    pub fn req_string(&mut self, key: &str) -> Result<Read<String>, TaskError> {
        self.string(key)?.ok_or_else(|| {
            self.err_here(Reason::Missing, format!("`{}` is required", self.full(key)))
        })
    }

    /// A boolean.
    pub fn bool(&mut self, key: &str) -> Result<Option<bool>, TaskError> {
        match self.take(key) {
            None => Ok(None),
            Some((_, Node::Bool(b))) => Ok(Some(b)),
            Some((span, _)) => {
                Err(self.err(&span, key, Reason::WrongType, "must be true or false"))
            }
        }
    }

    /// An unsigned integer.
    pub fn uint(&mut self, key: &str) -> Result<Option<u64>, TaskError> {
        match self.take(key) {
            None => Ok(None),
            Some((_, Node::Int(i))) if i >= 0 => Ok(Some(i as u64)),
            Some((span, _)) => {
                Err(self.err(&span, key, Reason::WrongType, "must be an integer >= 0"))
            }
        }
    }

    /// The keys of this table, in order.
    pub fn keys(&self) -> Vec<String> {
        self.map.keys().map(|k| k.get_ref().clone()).collect()
    }

    /// A table from a node read with [`Tbl::node`].
    pub fn child(&self, key: &str, span: Range<usize>, node: Node) -> Result<Tbl<'a>, TaskError> {
        match node {
            Node::Table(m) => Ok(Tbl {
                doc: self.doc,
                path: self.full(key),
                span,
                map: m,
                used: Vec::new(),
            }),
            _ => Err(self.err(&span, key, Reason::WrongType, "must be a table")),
        }
    }

    /// The raw node of a key (marks it read).
    pub fn node(&mut self, key: &str) -> Option<(Range<usize>, Node)> {
        self.take(key)
    }

    /// The keys present for `base` in `q`'s units: `(key, factor)`.
    fn unit_keys(&self, base: &str, q: Quantity<'_>) -> Vec<(String, f64)> {
        q.units
            .iter()
            .map(|(s, f)| {
                (
                    if s.is_empty() {
                        base.to_string()
                    } else {
                        format!("{base}_{s}")
                    },
                    *f,
                )
            })
            .filter(|(k, _)| self.has(k))
            .collect()
    }

    /// The names `base` may take in `q`'s units, for messages.
    pub fn spellings(base: &str, q: Quantity<'_>) -> String {
        q.units
            .iter()
            .map(|(s, _)| {
                if s.is_empty() {
                    format!("`{base}`")
                } else {
                    format!("`{base}_{s}`")
                }
            })
            .collect::<Vec<_>>()
            .join(" or ")
    }

    fn pick(&mut self, base: &str, q: Quantity<'_>) -> Result<Option<(String, f64)>, TaskError> {
        let keys = self.unit_keys(base, q);
        match keys.len() {
            0 => Ok(None),
            1 => Ok(keys.into_iter().next()),
            _ => {
                let (k, _) = &keys[1];
                let span = self.take(k).map(|s| s.0).unwrap_or(self.span.clone());
                Err(self.err(
                    &span,
                    k,
                    Reason::Conflict,
                    format!(
                        "give `{}` in one unit only ({} are both set)",
                        base,
                        keys.iter()
                            .map(|(k, _)| format!("`{k}`"))
                            .collect::<Vec<_>>()
                            .join(" and ")
                    ),
                ))
            }
        }
    }

    /// A finite number under `base` in one of `q`'s units, in SI.
    pub fn num(&mut self, base: &str, q: Quantity<'_>) -> Result<Option<Read<f64>>, TaskError> {
        let Some((key, f)) = self.pick(base, q)? else {
            return Ok(None);
        };
        let Some((span, node)) = self.take(&key) else {
            return Ok(None);
        };
        let v = number(&node)
            .ok_or_else(|| self.err(&span, &key, Reason::WrongType, "must be a number"))?;
        if !v.is_finite() {
            return Err(self.err(&span, &key, Reason::NotFinite, "must be finite"));
        }
        self.note_bare(base, &key, q, &span);
        Ok(Some(Read {
            value: v * f,
            key,
            span,
        }))
    }

    /// A required number (see [`Tbl::num`]).
    pub fn req_num(&mut self, base: &str, q: Quantity<'_>) -> Result<Read<f64>, TaskError> {
        self.num(base, q)?.ok_or_else(|| {
            self.err_here(
                Reason::Missing,
                format!("{} is required", Self::spellings(&self.full(base), q)),
            )
        })
    }

    /// An array of `n` finite numbers (`n = 0`: any length `>= 1`) under `base` in `q`'s
    /// units, in SI. With `scalar_ok`, a single number stands for all `n`.
    pub fn nums(
        &mut self,
        base: &str,
        q: Quantity<'_>,
        n: usize,
        scalar_ok: bool,
    ) -> Result<Option<Read<Vec<f64>>>, TaskError> {
        let Some((key, f)) = self.pick(base, q)? else {
            return Ok(None);
        };
        let Some((span, node)) = self.take(&key) else {
            return Ok(None);
        };
        let values = match (&node, scalar_ok) {
            (Node::Array(a), _) => a
                .iter()
                .map(|x| number(x.get_ref()))
                .collect::<Option<Vec<f64>>>(),
            (x, true) if n > 0 => number(x).map(|v| vec![v; n]),
            _ => None,
        };
        let what = match (n, scalar_ok) {
            (0, _) => "an array of numbers".to_string(),
            (n, false) => format!("an array of {n} numbers"),
            (n, true) => format!("a number or an array of {n} numbers"),
        };
        let values = values
            .ok_or_else(|| self.err(&span, &key, Reason::WrongType, format!("must be {what}")))?;
        if (n > 0 && values.len() != n) || values.is_empty() {
            return Err(self.err(
                &span,
                &key,
                Reason::OutOfRange,
                format!("must be {what} (has {})", values.len()),
            ));
        }
        if values.iter().any(|v| !v.is_finite()) {
            return Err(self.err(&span, &key, Reason::NotFinite, "every value must be finite"));
        }
        self.note_bare(base, &key, q, &span);
        Ok(Some(Read {
            value: values.into_iter().map(|v| v * f).collect(),
            key,
            span,
        }))
    }

    /// Refuses the keys nobody read, naming each with its line.
    pub fn finish(self) -> Result<(), TaskError> {
        for k in self.map.keys() {
            if !self.used.iter().any(|u| u == k.get_ref()) {
                return Err(TaskError::UnknownKey {
                    at: Box::new(self.doc.place(&k.span(), &self.full(k.get_ref()))),
                });
            }
        }
        Ok(())
    }
}

fn number(n: &Node) -> Option<f64> {
    match n {
        Node::Float(f) => Some(*f),
        Node::Int(i) => Some(*i as f64),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_lines_and_unknown_keys() {
        let warnings = RefCell::new(Vec::new());
        let places = RefCell::new(KeyPlaces::new("f.toml"));
        let text = "a = 1\n[t]\nspeed_mm_per_s = 2.5\nx_m = [1, 2, 3]\nbogus = 3\n";
        let doc = Doc {
            text,
            file: "f.toml",
            warnings: &warnings,
            places: &places,
        };
        let mut root = doc.parse().unwrap();
        let mut t = root.table("t").unwrap().unwrap();
        let s = t.req_num("speed", SPEED).unwrap();
        assert!((s.value - 2.5e-3).abs() < 1e-15);
        assert_eq!(s.key, "speed_mm_per_s");
        let x = t.nums("x", LENGTH, 3, false).unwrap().unwrap();
        assert_eq!(x.value, vec![1.0, 2.0, 3.0]);
        let e = t.finish().unwrap_err().to_string();
        assert!(e.contains("f.toml:5: t.bogus: unknown key"), "{e}");
        let two = Doc {
            text: "v_n = 1\nv_lbf = 2\n",
            file: "g",
            warnings: &warnings,
            places: &places,
        };
        let e = two
            .parse()
            .unwrap()
            .num("v", FORCE)
            .unwrap_err()
            .to_string();
        assert!(e.contains("g:2: v_lbf: give `v` in one unit only"), "{e}");
        let nan = Doc {
            text: "v_n = nan\n",
            file: "g",
            warnings: &warnings,
            places: &places,
        };
        assert!(nan.parse().unwrap().num("v", FORCE).is_err());
        let bad = Doc {
            text: "v_n = [1, 2\n",
            file: "h",
            warnings: &warnings,
            places: &places,
        };
        let Err(TaskError::Syntax { at, .. }) = bad.parse() else {
            panic!("a syntax error")
        };
        assert_eq!((at.file.as_str(), at.line), ("h", Some(1)));
        assert!(at.column.is_some() && at.key.is_empty(), "{at:?}");
        // Every key read is placed, with its table path.
        let p = places.borrow();
        let speed = p.find("t", "speed").unwrap();
        assert_eq!(
            (speed.key.as_str(), speed.line),
            ("t.speed_mm_per_s", Some(3))
        );
        assert!(p.find("t", "x").is_some() && p.find("t", "bogus").is_none());
        drop(p);
        assert!(warnings.borrow().is_empty(), "{:?}", warnings.borrow());
    }

    #[test]
    fn a_bare_key_of_a_quantity_with_units_is_read_and_warned_about() {
        const LEGACY: Quantity<'static> = Quantity {
            units: &[("n", 1.0), ("lbf", LBF), ("", LBF)],
        };
        let warnings = RefCell::new(Vec::new());
        let places = RefCell::new(KeyPlaces::new("f.toml"));
        let doc = Doc {
            text: "[r]\nvalue = 5.0\nother_n = 1.0\n",
            file: "f.toml",
            warnings: &warnings,
            places: &places,
        };
        let mut root = doc.parse().unwrap();
        let mut r = root.table("r").unwrap().unwrap();
        let v = r.req_num("value", LEGACY).unwrap();
        assert!((v.value - 5.0 * LBF).abs() < 1e-12);
        r.req_num("other", LEGACY).unwrap();
        // A key without a unit where the quantity has none is no warning.
        let w = warnings.borrow();
        assert_eq!(w.len(), 1, "{w:?}");
        assert_eq!(w[0].at.to_string(), "f.toml:2: r.value");
        assert_eq!((w[0].at.line, w[0].at.column), (Some(2), Some(9)));
        assert_eq!(
            w[0].to_string(),
            "f.toml:2: r.value: `value` has no unit in its name and is read in lbf: spell it `value_lbf`, or `value_n` in SI"
        );
    }
}
