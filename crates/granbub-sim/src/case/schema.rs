//! The TOML side of a case: the schema (the paper case with every optional field), merging a
//! file over its base, type checks, `--set key=value`, and the nearest valid key for a typo.

use super::*;

/// A value as echoed in an error: a number with more than 17 digits (1e308 written out) in
/// exponent form, a long text cut to its first 80 characters.
pub(super) fn echo(v: &str) -> String {
    match v.parse::<f64>() {
        Ok(x) if v.len() > 17 => return format!("{x:e}"),
        _ => {}
    }
    let n = v.chars().count();
    if n > 100 {
        let head: String = v.chars().take(80).collect();
        format!("{head}... ({n} characters)")
    } else {
        v.to_string()
    }
}

/// "line L, column C: " of a byte offset into `text`.
pub(super) fn at_line(text: &str, span: Option<std::ops::Range<usize>>) -> String {
    let Some(r) = span else {
        return String::new();
    };
    let before = &text[..r.start.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    format!("line {line}, column {col}: ")
}

/// The deserialisation error of a merged case table, if any.
pub(super) fn deserialize_error(table: &toml::Table) -> Option<String> {
    toml::Value::Table(table.clone())
        .try_into::<Case>()
        .err()
        .map(|e| one_line(&e))
}

/// Finds the value that a deserialisation error (`invalid value: integer -1, expected u64`,
/// `unknown variant`) is about: the first one whose replacement by the schema's value changes
/// the error. Returns `key = value: error`.
pub(super) fn locate_error(table: &toml::Table, msg: &str) -> String {
    let sch = schema();
    let mut leaves: Vec<(Vec<String>, toml::Value)> = Vec::new();
    for (k, v) in table {
        match v {
            toml::Value::Table(t) => {
                for (k2, v2) in t {
                    leaves.push((vec![k.clone(), k2.clone()], v2.clone()));
                }
            }
            v => leaves.push((vec![k.clone()], v.clone())),
        }
    }
    for (path, v) in leaves {
        let def = match path.as_slice() {
            [a] => sch.get(a),
            [a, b] => sch.get(a).and_then(|t| t.get(b)),
            _ => None,
        };
        let Some(def) = def else { continue };
        let mut trial = table.clone();
        match path.as_slice() {
            [a] => {
                trial.insert(a.clone(), def.clone());
            }
            [a, b] => {
                if let Some(toml::Value::Table(t)) = trial.get_mut(a) {
                    t.insert(b.clone(), def.clone());
                }
            }
            _ => {}
        }
        if deserialize_error(&trial).as_deref() != Some(msg) {
            return format!("{} = {}: {msg}", path.join("."), echo(&v.to_string()));
        }
    }
    msg.to_string()
}

pub(super) fn one_line(e: &toml::de::Error) -> String {
    e.message().replace('\n', " ")
}

pub(super) fn to_table(c: &Case) -> toml::Table {
    toml::Table::try_from(c).expect("a case always serialises")
}

/// The schema: the paper case with every optional field present.
pub(super) fn schema() -> toml::Table {
    let mut c = Case::paper();
    c.cluster.d_star = Some(1.0);
    c.cluster.drho_star = Some(1.0);
    c.time.dt = Some(1e-5);
    c.output.gas_window_start = Some(0.05);
    c.output.gas_window_end = Some(0.25);
    c.time.settle_rayleigh_fraction = Some(DEFAULT_SETTLE_RAYLEIGH_FRACTION);
    let mut t = to_table(&c);
    // written only when not the default
    t.insert(
        "neighbour".into(),
        toml::Value::try_from(NeighbourSpec::default()).expect("serialises"),
    );
    t
}

/// Alternative keys: setting one removes the other.
pub(super) const ALTERNATIVES: [(&str, &str); 3] = [
    ("cluster.d_star", "cluster.diameter"),
    ("cluster.drho_star", "cluster.density"),
    ("time.rayleigh_fraction", "time.dt"),
];

pub(super) fn alternative_of(path: &str) -> Option<&'static str> {
    ALTERNATIVES.iter().find_map(|&(a, b)| {
        if a == path {
            Some(b)
        } else if b == path {
            Some(a)
        } else {
            None
        }
    })
}

pub(super) fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// Checks that every key of `user` exists in `schema` (nearest name suggested) with the right type.
pub(super) fn check_keys(
    user: &toml::Table,
    schema: &toml::Table,
    prefix: &str,
) -> Result<(), CaseError> {
    for (k, v) in user {
        let path = join(prefix, k);
        let Some(s) = schema.get(k) else {
            let names: Vec<&str> = schema.keys().map(|s| s.as_str()).collect();
            return Err(CaseError(format!(
                "{path}: unknown key{}; valid keys here: {}",
                suggest(k, &names),
                names.join(", ")
            )));
        };
        match (s, v) {
            (toml::Value::Table(st), toml::Value::Table(ut)) => check_keys(ut, st, &path)?,
            _ => check_type(&path, s, v)?,
        }
    }
    Ok(())
}

pub(super) fn type_name(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Float(_) => "a number",
        toml::Value::Boolean(_) => "true or false",
        toml::Value::Datetime(_) => "a date",
        toml::Value::Array(_) => "an array",
        toml::Value::Table(_) => "a table",
    }
}

pub(super) fn check_type(
    path: &str,
    schema: &toml::Value,
    v: &toml::Value,
) -> Result<(), CaseError> {
    use toml::Value as V;
    let ok = matches!(
        (schema, v),
        (V::String(_), V::String(_))
            | (V::Integer(_), V::Integer(_))
            | (V::Float(_), V::Float(_) | V::Integer(_))
            | (V::Boolean(_), V::Boolean(_))
            | (V::Array(_), V::Array(_))
    );
    if ok {
        Ok(())
    } else {
        Err(CaseError(format!(
            "{path} = {v}: expected {}, got {}",
            type_name(schema),
            type_name(v)
        )))
    }
}

/// Deep merge of `user` into `base`; an alternative key removes its partner.
pub(super) fn merge(base: &mut toml::Table, user: toml::Table, prefix: &str) {
    for (k, v) in user {
        let path = join(prefix, &k);
        if let Some(alt) = alternative_of(&path) {
            let alt_key = alt.rsplit('.').next().unwrap_or(alt);
            base.remove(alt_key);
        }
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(bt)), toml::Value::Table(ut)) => merge(bt, ut, &path),
            (_, v) => {
                base.insert(k, coerce(v, &path));
            }
        }
    }
}

/// Integers where the schema wants a float become floats.
pub(super) fn coerce(v: toml::Value, path: &str) -> toml::Value {
    let sch = schema();
    let mut cur: Option<&toml::Value> = None;
    let mut t = &sch;
    for part in path.split('.') {
        cur = t.get(part);
        if let Some(toml::Value::Table(tt)) = cur {
            t = tt;
        }
    }
    match (cur, v) {
        (Some(toml::Value::Float(_)), toml::Value::Integer(i)) => toml::Value::Float(i as f64),
        (_, v) => v,
    }
}

/// Why a dotted key path does not name a value of the case schema ([`walk_schema`]).
pub(super) enum KeyPathError {
    /// No key `at` (the path up to the unknown part) in the table `here` (empty: the top);
    /// `hint` is the nearest valid name ([`suggest`]), `names` the valid keys there.
    Unknown {
        at: String,
        hint: String,
        here: String,
        names: String,
    },
    /// The whole path names a table, whose first key is `first`.
    Table { first: String },
    /// The part `at` (the path up to it) is a value, yet more parts follow.
    NotTable { at: String },
}

impl KeyPathError {
    /// "unknown ... key `at` (did you mean ...); valid keys in here: names", `what` naming
    /// the key ("key", "case key").
    fn unknown_text(what: &str, at: &str, hint: &str, here: &str, names: &str) -> String {
        format!(
            "unknown {what} `{at}`{hint}; valid keys{}: {names}",
            if here.is_empty() {
                String::new()
            } else {
                format!(" in {here}")
            }
        )
    }

    /// The message after the key path: [`Self::unknown_text`] with `what`, "`at` is a value, not
    /// a table", or `table(first key of the table)` for a path that ends at a table.
    fn text(self, what: &str, table: impl FnOnce(&str) -> String) -> String {
        match self {
            KeyPathError::Unknown {
                at,
                hint,
                here,
                names,
            } => Self::unknown_text(what, &at, &hint, &here, &names),
            KeyPathError::Table { first } => table(&first),
            KeyPathError::NotTable { at } => format!("`{at}` is a value, not a table"),
        }
    }
}

/// Walks the dotted key path `path` (`cluster.d_star`) down the case schema; returns the
/// schema's value (its default) at the end of the path.
pub(super) fn walk_schema<'s>(
    sch: &'s toml::Table,
    path: &str,
) -> Result<&'s toml::Value, KeyPathError> {
    let parts: Vec<&str> = path.split('.').collect();
    let mut s = sch;
    for (i, part) in parts.iter().enumerate() {
        let here = parts[..i].join(".");
        let Some(v) = s.get(*part) else {
            let names: Vec<&str> = s.keys().map(|s| s.as_str()).collect();
            return Err(KeyPathError::Unknown {
                at: join(&here, part),
                hint: suggest(part, &names),
                here,
                names: names.join(", "),
            });
        };
        match v {
            toml::Value::Table(t) if i + 1 < parts.len() => s = t,
            toml::Value::Table(t) => {
                return Err(KeyPathError::Table {
                    first: t.keys().next().map_or("key", |s| s.as_str()).to_string(),
                })
            }
            _ if i + 1 < parts.len() => {
                return Err(KeyPathError::NotTable {
                    at: join(&here, part),
                })
            }
            _ => return Ok(v),
        }
    }
    unreachable!("a split yields at least one part")
}

/// Applies one `--set key.path=value` override.
pub fn apply_set(table: &mut toml::Table, set: &str) -> Result<(), CaseError> {
    let (path, raw) = set.split_once('=').ok_or_else(|| {
        CaseError(format!(
            "--set {set}: expected key=value, e.g. --set cluster.d_star=2"
        ))
    })?;
    let path = path.trim();
    let raw = raw.trim();
    let sch = schema();
    let leaf = walk_schema(&sch, path).map_err(|e| {
        CaseError(format!(
            "--set {path}: {}",
            e.text("key", |first| format!(
                "`{path}` is a table; set one of its keys, e.g. {path}.{first}"
            ))
        ))
    })?;
    let value = match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
        Err(_) => toml::Value::String(raw.into()),
    };
    check_type(path, leaf, &value).map_err(|e| CaseError(format!("--set {}: {}", set, e.0)))?;
    // Build a nested table and merge it.
    let parts: Vec<&str> = path.split('.').collect();
    let last = parts[parts.len() - 1];
    let mut nested = toml::Table::new();
    nested.insert(last.to_string(), value);
    for part in parts[..parts.len() - 1].iter().rev() {
        let mut t = toml::Table::new();
        t.insert(part.to_string(), toml::Value::Table(nested));
        nested = t;
    }
    merge(table, nested, "");
    Ok(())
}

/// Checks that `path` (`cluster.d_star`) names a value of the case schema; the error names the
/// first unknown part with the nearest valid name (sweep files use it for their keys).
pub fn check_key(path: &str) -> Result<(), CaseError> {
    walk_schema(&schema(), path)
        .map(|_| ())
        .map_err(|e| case_key_error(path, e))
}

/// "PATH: unknown case key ...", "PATH: is a table of the case; ..." ([`KeyPathError::text`]).
pub(super) fn case_key_error(path: &str, e: KeyPathError) -> CaseError {
    CaseError(format!(
        "{path}: {}",
        e.text("case key", |_| {
            "is a table of the case; give one of its keys".into()
        })
    ))
}

/// " (did you mean `x`?)" for the nearest name: a name that starts with the word (or the word
/// with it), else the nearest within edit distance max(3, len/3); "" if none.
pub fn suggest(word: &str, names: &[&str]) -> String {
    let prefix = names
        .iter()
        .filter(|n| n.len() > 1 && (n.starts_with(word) || word.starts_with(**n)))
        .min_by_key(|n| n.len().abs_diff(word.len()));
    let near = || {
        names
            .iter()
            .map(|n| (levenshtein(word, n), *n))
            .filter(|(d, n)| *d <= 3.max(n.len() / 3))
            .min()
            .map(|(_, n)| n)
    };
    match (word.len() >= 2)
        .then_some(prefix)
        .flatten()
        .copied()
        .or_else(near)
    {
        Some(n) => format!(" (did you mean `{n}`?)"),
        None => String::new(),
    }
}

pub(super) fn levenshtein(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for i in 1..=a.len() {
        let mut cur = vec![i; b.len() + 1];
        for j in 1..=b.len() {
            let sub = prev[j - 1] + usize::from(a[i - 1] != b[j - 1]);
            cur[j] = sub.min(prev[j] + 1).min(cur[j - 1] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}
