//! Options named by words (`--format las`, `format = "las"`, `format="las"` in Python): each
//! option enum lists its values and their names once, here, for every front end. Serde uses the
//! same names (`rename_all = "lowercase"`); the command line builds its choices from [`Named`],
//! so no library needs to know how arguments are parsed.

/// An enum of options, each value with one name (and perhaps aliases).
pub trait Named: Copy + Eq + Send + Sync + 'static {
    /// Every value, in the order they are listed to users.
    const ALL: &'static [Self];
    /// The value's name (lowercase, as in files).
    fn name(self) -> &'static str;
    /// Other names accepted for the value.
    fn aliases(self) -> &'static [&'static str] {
        &[]
    }
    /// The value named `s` (ignoring ASCII case; aliases too), if any.
    fn from_name(s: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|v| {
            v.name().eq_ignore_ascii_case(s)
                || v.aliases().iter().any(|a| a.eq_ignore_ascii_case(s))
        })
    }
    /// The names joined for a message: `a, b or c`.
    fn choices() -> String {
        let names: Vec<&str> = Self::ALL.iter().map(|v| v.name()).collect();
        match names.split_last() {
            Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
            _ => names.join(""),
        }
    }
}

/// Implements [`Named`] (and `Display`, the name) for a field-less enum: `named!(Format { Las = "las", Xyz = "xyz" | "txt" })`.
#[macro_export]
macro_rules! named {
    ($t:ident { $($v:ident = $name:literal $(| $alias:literal)*),+ $(,)? }) => {
        impl $crate::named::Named for $t {
            const ALL: &'static [Self] = &[$($t::$v),+];
            fn name(self) -> &'static str {
                match self { $($t::$v => $name),+ }
            }
            fn aliases(self) -> &'static [&'static str] {
                match self { $($t::$v => &[$($alias),*]),+ }
            }
        }
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str($crate::named::Named::name(*self))
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::Named;

    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    enum Fruit {
        Apple,
        Pear,
        Fig,
    }
    crate::named!(Fruit { Apple = "apple", Pear = "pear" | "poire", Fig = "fig" });

    #[test]
    fn names_aliases_and_case_are_accepted() {
        assert_eq!(Fruit::from_name("APPLE"), Some(Fruit::Apple));
        assert_eq!(Fruit::from_name("Poire"), Some(Fruit::Pear));
        assert_eq!(Fruit::from_name("plum"), None);
        assert_eq!(Fruit::choices(), "apple, pear or fig");
        assert_eq!(Fruit::Fig.name(), "fig");
        assert_eq!(Fruit::Pear.to_string(), "pear");
    }
}
