//! Limits of the core's readers, so that a small hostile file costs little.
//!
//! The YAML reader (libyaml's algorithm) checks every pending key of every open flow
//! collection at each token: text nested 100 000 brackets deep costs minutes before
//! any depth limit of the deserializer is met. [`check_yaml_depth`] refuses it in one
//! pass first.

/// Largest scenario file the core reads [bytes]: 16 MiB, far above any world drawn
/// by hand (a larger one is refused before it is parsed).
pub const MAX_SCENARIO_BYTES: u64 = 16 << 20;

/// Largest map YAML the core reads [bytes]: it holds a few keys.
pub const MAX_MAP_YAML_BYTES: u64 = 1 << 20;

/// Deepest nesting of flow collections (`[`, `{`) a YAML reader of the core takes.
pub const MAX_YAML_DEPTH: usize = 64;

/// The 1-based line and column where `text` (YAML) opens a flow collection deeper
/// than [`MAX_YAML_DEPTH`], or `None`: one pass over the characters, skipping
/// quoted scalars and comments.
///
/// ```
/// use radhar::limits::check_yaml_depth;
/// assert_eq!(check_yaml_depth("a: [[1, 2], {b: 3}]"), None);
/// let deep = format!("a: {}", "[".repeat(100));
/// assert_eq!(check_yaml_depth(&deep), Some((1, 68)));
/// ```
pub fn check_yaml_depth(text: &str) -> Option<(usize, usize)> {
    let mut depth = 0usize;
    let mut found = None;
    scan_yaml(text, |line, column, _, c| {
        if c == '[' || c == '{' {
            depth += 1;
            if depth > MAX_YAML_DEPTH {
                found = Some((line, column));
                return false;
            }
        } else if (c == ']' || c == '}') && depth > 0 {
            depth -= 1;
        }
        true
    });
    found
}

/// The 1-based line and column of the first alias (`*name`) in `text` (YAML), or
/// `None`. A reader whose files hold a few plain keys (a map's YAML) refuses every
/// alias: an alias of an alias of a list (the billion laughs) is expanded by the
/// YAML reader before its own repetition limit stops it, gigabytes later.
///
/// ```
/// use radhar::limits::find_yaml_alias;
/// assert_eq!(find_yaml_alias("image: 'a*b.pgm'  # *not"), None);
/// assert_eq!(find_yaml_alias("a: &x [1]\nb: [*x, *x]"), Some((2, 5)));
/// ```
pub fn find_yaml_alias(text: &str) -> Option<(usize, usize)> {
    let mut found = None;
    scan_yaml(text, |line, column, previous, c| {
        let starts_token =
            previous.is_whitespace() || matches!(previous, ':' | '-' | '[' | '{' | ',');
        if c == '*' && starts_token {
            found = Some((line, column));
            return false;
        }
        true
    });
    found
}

/// Calls `visit(line, column, previous, c)` (1-based) for each character of `text`
/// (YAML) outside quoted scalars and comments, until it returns false.
fn scan_yaml(text: &str, mut visit: impl FnMut(usize, usize, char, char) -> bool) {
    let (mut line, mut column) = (1usize, 0usize);
    let mut quote: Option<char> = None;
    let (mut comment, mut escaped) = (false, false);
    let mut previous = '\n';
    for c in text.chars() {
        column += 1;
        if c == '\n' {
            line += 1;
            column = 0;
            comment = false;
        } else if comment {
        } else if let Some(q) = quote {
            if escaped {
                escaped = false;
            } else if q == '"' && c == '\\' {
                escaped = true;
            } else if c == q {
                quote = None;
            }
        } else if c == '#' && previous.is_whitespace() {
            comment = true;
        } else if (c == '"' || c == '\'')
            && (previous.is_whitespace() || matches!(previous, ':' | '-' | '[' | '{' | ','))
        {
            // A quote opens a scalar only where a token starts (not in `it's`).
            quote = Some(c);
        } else if !visit(line, column, previous, c) {
            return;
        }
        previous = c;
    }
}
