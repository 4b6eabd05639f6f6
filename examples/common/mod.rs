//! What the timing and study examples share: their settings come from environment variables.

/// The value of environment variable `key`, or `default` when it is not set. A value that does
/// not parse stops the example with a message naming the variable, what it holds and what was
/// expected (a typo must not run the default silently).
pub fn env<T: std::str::FromStr>(key: &str, default: T) -> T {
    env_opt(key).unwrap_or(default)
}

/// As [`env`], `None` when the variable is not set.
pub fn env_opt<T: std::str::FromStr>(key: &str) -> Option<T> {
    let s = std::env::var(key).ok()?;
    match s.trim().parse() {
        Ok(v) => Some(v),
        Err(_) => {
            eprintln!("{key}={s:?}: expected a {}", std::any::type_name::<T>());
            std::process::exit(2)
        }
    }
}
