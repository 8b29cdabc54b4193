//! The command line's argument structs for the library requests (ripgrep's split of flags and
//! the typed arguments the searcher takes): each `*Flags` derives clap and converts into the
//! library's own request (`survey::Overrides`, `dataset::Request`, `cluster::Recipe`,
//! `view::ViewRequest`, `calib::CalibrationRequest`; `eval` and `generate` flags become an
//! `eval::EvalRequest` and `plantgen::PlantParams` in their commands). Libraries never see
//! clap; only the binary knows flag syntax.

pub mod calibrate;
pub mod cluster;
pub mod dataset;
pub mod eval;
pub mod generate;
pub mod survey;
pub mod view;

use clap::builder::{PossibleValue, TypedValueParser};
use geom::named::Named;
use std::marker::PhantomData;

/// Parses one of a library enum's named values ([`Named`]): the possible values are listed in
/// `--help` and in clap's errors, case ignored, aliases accepted.
#[derive(Clone)]
pub struct Choice<T>(PhantomData<T>);

/// The parser of `T`'s names, for `#[arg(value_parser = choice::<T>())]`.
pub fn choice<T: Named>() -> Choice<T> {
    Choice(PhantomData)
}

impl<T: Named> TypedValueParser for Choice<T> {
    type Value = T;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<T, clap::Error> {
        let names = clap::builder::PossibleValuesParser::new(self.possible());
        let name = names.parse_ref(cmd, arg, value)?;
        Ok(T::from_name(&name).expect("a listed name names a value"))
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        Some(Box::new(self.possible().into_iter()))
    }
}

impl<T: Named> Choice<T> {
    fn possible(&self) -> Vec<PossibleValue> {
        T::ALL
            .iter()
            .map(|v| PossibleValue::new(v.name()).aliases(v.aliases().iter().copied()))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cmd {
        #[arg(long, value_parser = choice::<io::Format>(), ignore_case = true)]
        format: Option<io::Format>,
    }

    #[test]
    fn choices_parse_names_aliases_and_case_and_refuse_others() {
        let f = |a: &[&str]| Cmd::try_parse_from(a).map(|c| c.format);
        assert_eq!(f(&["x", "--format", "LAZ"]).unwrap(), Some(io::Format::Laz));
        assert_eq!(f(&["x", "--format", "txt"]).unwrap(), Some(io::Format::Xyz));
        let e = f(&["x", "--format", "las2"]).unwrap_err().to_string();
        assert!(e.contains("possible values") && e.contains("e57"), "{e}");
    }
}
