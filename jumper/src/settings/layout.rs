//! Saving over a settings file keeps what the user wrote around the values:
//! comments, blank lines, the order of keys and tables, inline tables, and
//! the spelling of every number that did not change (`30` stays `30`, not
//! `30.0`). Only the values that changed are rewritten, so a file under
//! version control shows one line changed for one node dragged.
//!
//! The merge works on the two documents' syntax trees (`toml_edit`): the
//! old file's tree, and the tree of the text [`Settings::to_toml_string`]
//! writes. Keys the new text lacks are dropped, keys it adds are appended
//! to their table, unless they only restate a default: the program writes
//! every key of a table (`[optimize]` has some forty), a user only the few
//! that matter. The caller checks that the merged text reads back as the
//! settings it saves, and writes the fresh text when it does not.
//!
//! [`Settings::to_toml_string`]: super::Settings::to_toml_string

use toml_edit::{DocumentMut, InlineTable, Item, Table, Value};

/// `new` (a whole settings file as [`Settings::to_toml_string`] writes it)
/// in the layout of `old`, or `None` when `old` is not a TOML document.
/// A key `old` lacks is left out again where `reads_the_same` says the text
/// without it still reads as `new` (it restated a default).
///
/// [`Settings::to_toml_string`]: super::Settings::to_toml_string
pub(super) fn keep_layout(
    old: &str,
    new: &str,
    reads_the_same: impl Fn(&str) -> bool,
) -> Option<String> {
    let old: DocumentMut = old.parse().ok()?;
    let new: DocumentMut = new.parse().ok()?;
    let mut merged = old.clone();
    merge_table(merged.as_table_mut(), new.as_table());
    let mut added = Vec::new();
    key_paths(merged.as_item(), &mut Vec::new(), &mut added);
    added.retain(|path| find(old.as_item(), path).is_none());
    // Leaves before the tables that hold them (they come after them).
    for path in added.iter().rev() {
        let mut trial = merged.clone();
        if remove(trial.as_item_mut(), path) && reads_the_same(&trial.to_string()) {
            merged = trial;
        }
    }
    Some(merged.to_string())
}

/// Every key path under `item`, a table's before its keys'.
fn key_paths(item: &Item, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    let mut visit = |key: &str, inner: &Item, prefix: &mut Vec<String>| {
        prefix.push(key.to_string());
        out.push(prefix.clone());
        key_paths(inner, prefix, out);
        prefix.pop();
    };
    match item {
        Item::Table(t) => {
            for (key, inner) in t.iter() {
                visit(key, inner, prefix);
            }
        }
        Item::Value(Value::InlineTable(t)) => {
            for (key, value) in t.iter() {
                visit(key, &Item::Value(value.clone()), prefix);
            }
        }
        _ => {}
    }
}

/// The item at `path`, through tables and inline tables.
fn find<'a>(item: &'a Item, path: &[String]) -> Option<&'a Item> {
    match path.split_first() {
        None => Some(item),
        Some((key, rest)) => match item {
            Item::Table(t) => find(t.get(key)?, rest),
            Item::Value(Value::InlineTable(t)) => {
                let (_, inner) = t.get_key_value(key)?;
                find(inner, rest)
            }
            _ => None,
        },
    }
}

/// Removes the key at `path` under `item`; whether there was one.
fn remove(item: &mut Item, path: &[String]) -> bool {
    match (path, item) {
        ([last], Item::Table(t)) => t.remove(last).is_some(),
        ([last], Item::Value(Value::InlineTable(t))) => t.remove(last).is_some(),
        ([key, rest @ ..], Item::Table(t)) => t.get_mut(key).is_some_and(|i| remove(i, rest)),
        ([key, rest @ ..], Item::Value(Value::InlineTable(t))) => t
            .get_key_value_mut(key)
            .is_some_and(|(_, i)| remove(i, rest)),
        _ => false,
    }
}

/// Makes `old` hold `new`'s keys and values, keeping `old`'s formatting
/// wherever a key survives.
fn merge_table(old: &mut Table, new: &Table) {
    old.retain(|key, _| new.contains_key(key));
    for (key, new_item) in new.iter() {
        match old.get_mut(key) {
            Some(old_item) => merge_item(old_item, new_item),
            None => {
                old.insert(key, unplaced(new_item.clone()));
            }
        }
    }
}

fn merge_item(old: &mut Item, new: &Item) {
    match (old, new) {
        (Item::Table(old), Item::Table(new)) => merge_table(old, new),
        (Item::Value(old), Item::Value(new)) => merge_value(old, new),
        // A table the user wrote inline stays inline (the program writes
        // only standard tables).
        (Item::Value(Value::InlineTable(old)), Item::Table(new)) => {
            merge_inline(old, &new.clone().into_inline_table())
        }
        // A value that became a table, or the other way: the new form, in
        // the old one's place.
        (old, new) => *old = unplaced(new.clone()),
    }
}

fn merge_value(old: &mut Value, new: &Value) {
    if same_value(old, new) {
        return;
    }
    match (&mut *old, new) {
        (Value::Array(old), Value::Array(new)) if old.len() == new.len() => {
            for (i, new) in new.iter().enumerate() {
                if let Some(old) = old.get_mut(i) {
                    merge_value(old, new);
                }
            }
        }
        (Value::InlineTable(old), Value::InlineTable(new)) => merge_inline(old, new),
        (old, new) => {
            // The new value with the old one's surroundings (a comment
            // after it on the line, the spaces before it).
            let decor = old.decor().clone();
            *old = new.clone();
            *old.decor_mut() = decor;
        }
    }
}

fn merge_inline(old: &mut InlineTable, new: &InlineTable) {
    old.retain(|key, _| new.contains_key(key));
    for (key, new_value) in new.iter() {
        match old.get_mut(key) {
            Some(old_value) => merge_value(old_value, new_value),
            None => {
                old.insert(key, new_value.clone());
            }
        }
    }
}

/// Whether two plain values read the same: numbers by value, so that an
/// integer the user wrote stays as written when the float equals it, and
/// bit for bit (a `-0.0` saved is not the `0` it replaces).
fn same_value(old: &Value, new: &Value) -> bool {
    let number = |v: &Value| match v {
        Value::Integer(i) => Some(*i.value() as f64),
        Value::Float(x) => Some(*x.value()),
        _ => None,
    };
    match (old, new) {
        (Value::String(a), Value::String(b)) => a.value() == b.value(),
        (Value::Boolean(a), Value::Boolean(b)) => a.value() == b.value(),
        _ => match (number(old), number(new)) {
            (Some(a), Some(b)) => a.to_bits() == b.to_bits(),
            _ => false,
        },
    }
}

/// An item from the new document, its tables without their place in it:
/// they are then written after the old document's table they join.
fn unplaced(mut item: Item) -> Item {
    fn clear(table: &mut Table) {
        table.set_position(None);
        for (_, item) in table.iter_mut() {
            if let Item::Table(t) = item {
                clear(t);
            }
        }
    }
    if let Item::Table(t) = &mut item {
        clear(t);
    }
    item
}

#[cfg(test)]
mod tests {
    use super::*;

    const OLD: &str = "\
# My squat for task 3: deeper knee.
format = \"jumper-settings/1\"

[pose]
ankle = 30   # degrees
knee = 95.0
hip = 90.0

[passive]
ground = true
ligament = false

[controls]
duration = 0.5
# the toe holds still
toe   = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
ankle = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]
knee  = [
  100.0, 100.0, 100.0, 100.0, 100.0,  # first half
  200.0, 200.0, 200.0, 200.0, 200.0,
]
hip   = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
";

    fn new_text(knee6: f64, ground: bool) -> String {
        format!(
            "format = \"jumper-settings/1\"\n\
             [pose]\nankle = 30.0\nknee = 95.0\nhip = 90.0\n\
             [passive]\nground = {ground}\nligament = false\n\
             [controls]\nduration = 0.5\n\
             toe = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n\
             ankle = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]\n\
             knee = [100.0, 100.0, 100.0, 100.0, 100.0, {knee6:?}, 200.0, 200.0, 200.0, 200.0]\n\
             hip = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n"
        )
    }

    #[test]
    fn unchanged_values_leave_the_file_as_it_was() {
        assert_eq!(
            keep_layout(OLD, &new_text(200.0, true), |_| false).unwrap(),
            OLD
        );
    }

    #[test]
    fn a_changed_value_is_the_only_change() {
        let merged = keep_layout(OLD, &new_text(250.5, false), |_| false).unwrap();
        let expect = OLD
            .replace("ground = true", "ground = false")
            .replace("  200.0, 200.0, 200.0", "  250.5, 200.0, 200.0");
        assert_eq!(merged, expect);
    }

    #[test]
    fn keys_come_and_go_with_the_settings() {
        let new = format!(
            "{}[optimize]\nfree_curves = [\"knee\", \"hip\"]\n",
            new_text(200.0, true).replace("ligament = false\n", "")
        );
        let merged = keep_layout(OLD, &new, |_| false).unwrap();
        assert!(!merged.contains("ligament"), "{merged}");
        assert!(
            merged.ends_with("\n[optimize]\nfree_curves = [\"knee\", \"hip\"]\n"),
            "{merged}"
        );
        assert!(merged.starts_with("# My squat for task 3"), "{merged}");
    }

    /// A table written inline (with a comment after it) stays as written
    /// while its values do, and only a changed value changes in it.
    #[test]
    fn an_inline_table_stays_inline() {
        let old = "format = \"jumper-settings/1\"\n\
                   [optimize]\n\
                   envelope.hip = { extension_t0 = 500, flexion_t0 = 250.0 }  # my hip\n";
        let new = "format = \"jumper-settings/1\"\n\
                   [optimize.envelope.hip]\nextension_t0 = 500.0\nflexion_t0 = 250.0\n";
        assert_eq!(keep_layout(old, new, |_| false).unwrap(), old);
        let merged = keep_layout(old, &new.replace("250.0", "260.5"), |_| false).unwrap();
        assert_eq!(merged, old.replace("250.0", "260.5"));
    }

    #[test]
    fn not_toml_is_none() {
        assert!(keep_layout("[pose\nankle = ", &new_text(1.0, true), |_| true).is_none());
    }
}
