//! A JSON value borrowed from the scene's text, laid out flat: what the
//! loader walks.
//!
//! `serde_json::Value` copies every key into a `String` and every object
//! into a `BTreeMap`; on a scene of 100,000 objects building and dropping
//! that tree was most of the load (437 MB and 0.83 s for a 25 MB file). A
//! tree of our own that borrowed keys and strings still allocated a vector
//! for each object and vector (five or six an object) and took 110 ms to
//! build for that file. A [`Tape`] holds a value as one sequence of
//! [`Entry`]s in document order (a container's entry says where it ends),
//! keys and strings borrowed from the text where they have no escapes. The
//! loader reads each object into the same tape, cleared in between
//! (`parse.rs`), so after the first object a load allocates nothing for the
//! tree: 85 ms for the same file.

use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};
use serde_json::Value;
use std::borrow::Cow;
use std::fmt;

/// One value or key of a [`Tape`].
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Entry<'t> {
    Null,
    Bool(bool),
    /// Every JSON number as the nearest f64 (as `Value::as_f64` reads it).
    Number(f64),
    String(Cow<'t, str>),
    /// An array: its elements follow, up to (not including) the entry at `end`.
    Array {
        end: usize,
    },
    /// An object: its fields follow up to `end`, each a [`Entry::Key`] and
    /// then its value, in file order.
    Object {
        end: usize,
    },
    /// A key and its [`fingerprint`].
    Key(Cow<'t, str>, u32),
}

/// A key's length, first, middle and last byte: one comparison that tells
/// apart any two keys of the scene format, so a lookup compares strings only
/// for the key it finds (most of a load's walk was string comparisons).
#[inline]
pub(super) fn fingerprint(key: &str) -> u32 {
    match key.as_bytes() {
        [] => 0,
        b @ [first, ..] => {
            let n = b.len();
            (n as u32 & 0xff) | (*first as u32) << 8 | (b[n / 2] as u32) << 16 | (b[n - 1] as u32) << 24
        }
    }
}

/// Whether `key`, whose fingerprint is `print`, is `wanted`.
#[inline]
pub(super) fn same_key(key: &str, print: u32, wanted: &str) -> bool {
    print == fingerprint(wanted) && key == wanted
}

/// A JSON value as [`Entry`]s; the value is at index 0 and a value's
/// children are found by index.
pub(super) type Tape<'t> = Vec<Entry<'t>>;

/// The index just past the value at `at` (past its children, if any).
pub(super) fn skip(tape: &[Entry], at: usize) -> usize {
    match tape[at] {
        Entry::Array { end } | Entry::Object { end } => end,
        _ => at + 1,
    }
}

/// The fields of the object at `at`, as (key, its fingerprint, index of the
/// value), in file order; none if it is not an object.
pub(super) fn fields<'a, 't>(
    tape: &'a [Entry<'t>],
    at: usize,
) -> impl Iterator<Item = (&'a str, u32, usize)> + use<'a, 't> {
    let end = match tape[at] {
        Entry::Object { end } => end,
        _ => at + 1,
    };
    let mut next = at + 1;
    std::iter::from_fn(move || {
        if next >= end {
            return None;
        }
        let Entry::Key(key, print) = &tape[next] else { unreachable!("an object's entries alternate key, value") };
        let value = next + 1;
        next = skip(tape, value);
        Some((key.as_ref(), *print, value))
    })
}

/// The elements of the array at `at`, as indices; none if it is not an array.
pub(super) fn items<'a>(tape: &'a [Entry], at: usize) -> impl Iterator<Item = usize> + use<'a> {
    let end = match tape[at] {
        Entry::Array { end } => end,
        _ => at + 1,
    };
    let mut next = at + 1;
    std::iter::from_fn(move || {
        (next < end).then(|| {
            let item = next;
            next = skip(tape, item);
            item
        })
    })
}

/// The value of `key` in the object at `at`: the last one if the key is
/// given twice (as in `serde_json::Value`).
pub(super) fn get(tape: &[Entry], at: usize, key: &str) -> Option<usize> {
    let print = fingerprint(key);
    fields(tape, at).filter(|&(k, p, _)| p == print && k == key).map(|(_, _, v)| v).last()
}

pub(super) fn type_name(entry: &Entry) -> &'static str {
    match entry {
        Entry::Null => "null",
        Entry::Bool(_) => "a boolean",
        Entry::Number(_) => "a number",
        Entry::String(_) => "a string",
        Entry::Array { .. } => "an array",
        Entry::Object { .. } => "an object",
        Entry::Key(..) => unreachable!("a key is not a value"),
    }
}

/// The same value, borrowed from a `serde_json::Value` (what the Python API
/// hands over for a `render` block).
pub(super) fn from_value<'t>(value: &'t Value, tape: &mut Tape<'t>) {
    match value {
        Value::Null => tape.push(Entry::Null),
        Value::Bool(b) => tape.push(Entry::Bool(*b)),
        Value::Number(n) => tape.push(Entry::Number(n.as_f64().unwrap_or(f64::NAN))),
        Value::String(s) => tape.push(Entry::String(Cow::Borrowed(s))),
        Value::Array(items) => {
            let at = tape.len();
            tape.push(Entry::Array { end: 0 });
            for item in items {
                from_value(item, tape);
            }
            tape[at] = Entry::Array { end: tape.len() };
        }
        Value::Object(map) => {
            let at = tape.len();
            tape.push(Entry::Object { end: 0 });
            for (key, item) in map {
                tape.push(Entry::Key(Cow::Borrowed(key), fingerprint(key)));
                from_value(item, tape);
            }
            tape[at] = Entry::Object { end: tape.len() };
        }
    }
}

/// Appends whatever value comes to the tape.
pub(super) struct Push<'a, 't>(pub(super) &'a mut Tape<'t>);

impl<'de> DeserializeSeed<'de> for Push<'_, 'de> {
    type Value = ();

    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<(), D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Push<'_, 'de> {
    type Value = ();

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("any JSON value")
    }

    fn visit_unit<E>(self) -> Result<(), E> {
        self.0.push(Entry::Null);
        Ok(())
    }

    fn visit_bool<E>(self, v: bool) -> Result<(), E> {
        self.0.push(Entry::Bool(v));
        Ok(())
    }

    fn visit_i64<E>(self, v: i64) -> Result<(), E> {
        self.0.push(Entry::Number(v as f64));
        Ok(())
    }

    fn visit_u64<E>(self, v: u64) -> Result<(), E> {
        self.0.push(Entry::Number(v as f64));
        Ok(())
    }

    fn visit_f64<E>(self, v: f64) -> Result<(), E> {
        self.0.push(Entry::Number(v));
        Ok(())
    }

    fn visit_borrowed_str<E>(self, v: &'de str) -> Result<(), E> {
        self.0.push(Entry::String(Cow::Borrowed(v)));
        Ok(())
    }

    fn visit_str<E>(self, v: &str) -> Result<(), E> {
        self.0.push(Entry::String(Cow::Owned(v.to_owned())));
        Ok(())
    }

    fn visit_string<E>(self, v: String) -> Result<(), E> {
        self.0.push(Entry::String(Cow::Owned(v)));
        Ok(())
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let at = self.0.len();
        self.0.push(Entry::Array { end: 0 });
        while seq.next_element_seed(Push(self.0))?.is_some() {}
        self.0[at] = Entry::Array { end: self.0.len() };
        Ok(())
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        let at = self.0.len();
        self.0.push(Entry::Object { end: 0 });
        while let Some(Key(key)) = map.next_key()? {
            let print = fingerprint(&key);
            self.0.push(Entry::Key(key, print));
            map.next_value_seed(Push(self.0))?;
        }
        self.0[at] = Entry::Object { end: self.0.len() };
        Ok(())
    }
}

/// An object's key, borrowed from the text when it has no escapes.
pub(super) struct Key<'t>(pub(super) Cow<'t, str>);

impl<'de> Deserialize<'de> for Key<'de> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct KeyVisitor;
        impl<'de> Visitor<'de> for KeyVisitor {
            type Value = Key<'de>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a key")
            }
            fn visit_borrowed_str<E: de::Error>(self, v: &'de str) -> Result<Key<'de>, E> {
                Ok(Key(Cow::Borrowed(v)))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Key<'de>, E> {
                Ok(Key(Cow::Owned(v.to_owned())))
            }
            fn visit_string<E: de::Error>(self, v: String) -> Result<Key<'de>, E> {
                Ok(Key(Cow::Owned(v)))
            }
        }
        deserializer.deserialize_str(KeyVisitor)
    }
}

use serde::Deserialize;

#[cfg(test)]
mod tests {
    use super::*;

    fn tape(text: &str) -> Tape<'_> {
        let mut tape = Tape::new();
        Push(&mut tape).deserialize(&mut serde_json::Deserializer::from_str(text)).unwrap();
        tape
    }

    #[test]
    fn a_tape_reads_back_as_serde_json_reads_the_text() {
        let text = r#"{"a": [1, {"b": null, "c": [true, "x\"y"]}, []], "d": {}, "a": 2.5, "e": "z"}"#;
        let tape = tape(text);
        let value: Value = serde_json::from_str(text).unwrap();
        let mut from = Tape::new();
        from_value(&value, &mut from);
        // serde_json keeps the last of a repeated key (and sorts keys): compare by lookup.
        for key in ["a", "e"] {
            let (ours, theirs) = (get(&tape, 0, key).unwrap(), get(&from, 0, key).unwrap());
            assert_eq!(tape[ours], from[theirs], "{key}");
        }
        assert_eq!(fields(&from, get(&from, 0, "d").unwrap()).count(), 0);
        assert_eq!(tape[get(&tape, 0, "a").unwrap()], Entry::Number(2.5));
        assert_eq!(fields(&tape, 0).map(|(k, _, _)| k).collect::<Vec<_>>(), ["a", "d", "a", "e"]);
        let first_a = fields(&tape, 0).next().unwrap().2;
        let elements: Vec<usize> = items(&tape, first_a).collect();
        assert_eq!(elements.len(), 3);
        assert_eq!(tape[elements[0]], Entry::Number(1.0));
        let inner = elements[1];
        assert_eq!(tape[get(&tape, inner, "b").unwrap()], Entry::Null);
        let c: Vec<&Entry> = items(&tape, get(&tape, inner, "c").unwrap()).map(|i| &tape[i]).collect();
        assert_eq!(c, [&Entry::Bool(true), &Entry::String(Cow::Owned("x\"y".into()))]);
        assert_eq!(items(&tape, elements[2]).count(), 0);
        assert_eq!(fields(&tape, get(&tape, 0, "d").unwrap()).count(), 0);
        // The walk leaves nothing out: the last field's value ends the tape.
        assert_eq!(skip(&tape, 0), tape.len());
        assert_eq!(get(&tape, 0, "missing"), None);
    }

    #[test]
    fn keys_whose_fingerprints_collide_are_still_told_apart() {
        // The format's keys do not collide (parse.rs tests that); others may,
        // at the cost of a string comparison.
        let tape = tape(r#"{"axbc": 1, "aybc": 2}"#);
        assert_eq!(fingerprint("axbc"), fingerprint("aybc"));
        assert_eq!(tape[get(&tape, 0, "aybc").unwrap()], Entry::Number(2.0));
        assert!(same_key("axbc", fingerprint("axbc"), "axbc") && !same_key("axbc", fingerprint("axbc"), "aybc"));
    }
}
