//! Each enum a user names (a fidelity, a feedback, a start) is named once, here by [`named`]: the name
//! every interface prints and parses, `Display`, and `FromStr` whose error lists the names it knows.

/// Implements `name()`, `Display` and `FromStr` for an enum from one table of its variants' names (each
/// optionally followed by `| "older-name"`s that are still read); an unknown name is
/// [`crate::Error::UnknownName`] of `kind`, listing the known ones in the table's order.
macro_rules! named {
    ($ty:ident, $kind:literal, [$($variant:ident = $name:literal $(| $alias:literal)*),+ $(,)?]) => {
        impl $ty {
            /// The name every interface uses for it.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name,)+
                }
            }
        }

        impl std::fmt::Display for $ty {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $ty {
            type Err = crate::Error;
            fn from_str(s: &str) -> crate::Result<Self> {
                match s {
                    $($name $(| $alias)* => Ok($ty::$variant),)+
                    _ => Err(crate::Error::UnknownName {
                        kind: $kind,
                        got: crate::error::echo(s),
                        expected: [$($name),+].join(", "),
                    }),
                }
            }
        }
    };
}

pub(crate) use named;

#[cfg(test)]
mod tests {
    #[derive(Debug, Clone, Copy, PartialEq)]
    enum Colour {
        Red,
        DeepBlue,
    }
    super::named!(Colour, "colour", [Red = "red", DeepBlue = "deep-blue" | "navy"]);

    #[test]
    fn names_round_trip_and_an_unknown_one_lists_the_known() {
        for c in [Colour::Red, Colour::DeepBlue] {
            assert_eq!(c.name().parse::<Colour>().unwrap(), c);
            assert_eq!(c.to_string(), c.name());
        }
        assert_eq!("navy".parse::<Colour>().unwrap(), Colour::DeepBlue);
        assert_eq!(Colour::DeepBlue.name(), "deep-blue");
        let e = "green".parse::<Colour>().unwrap_err().to_string();
        assert!(e.contains("colour") && e.contains("red, deep-blue"), "{e}");
    }
}
