//! Column selection ("Column selection" in the [module docs](super)): the
//! [`ColumnSel`] a user gives with `--column`, the default rule (the only
//! column, `acc`, the only non-auxiliary column, else an error), and turning
//! a [`Table`] into the selected [`Signal`] with its `t`/`angle_deg` axes.
//! Not from the paper: the input conventions of DESIGN.md §3.
//!
//! What it may touch: nothing outside memory; it reads no file.

use std::fmt;
use std::str::FromStr;

use super::{IoError, Signal, Table};

/// A column selection: a header name or a 0-based index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ColumnSel {
    /// Column by header name (exact match first, then case-insensitive).
    Name(String),
    /// Column by 0-based index (for WAV the channel, for 2-D NPY the index
    /// along the shorter axis).
    Index(usize),
}

impl FromStr for ColumnSel {
    type Err = std::convert::Infallible;

    /// A string of ASCII digits is an index, anything else a name.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim();
        if !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()) {
            if let Ok(i) = s.parse::<usize>() {
                return Ok(ColumnSel::Index(i));
            }
        }
        Ok(ColumnSel::Name(s.to_string()))
    }
}

impl ColumnSel {
    /// The selection of `--variable V` and `--column C` together: `V/C`
    /// (column `C` of the matrix variable, or the channel `C` of the TDMS
    /// group, `V`), `V` alone, or `C` alone (a name or an index).
    pub fn from_options(variable: Option<&str>, column: Option<&str>) -> Option<ColumnSel> {
        match (variable.map(str::trim), column.map(str::trim)) {
            (Some(v), Some(c)) => Some(ColumnSel::Name(format!("{v}/{c}"))),
            (Some(v), None) => Some(ColumnSel::Name(v.to_string())),
            (None, Some(c)) => c.parse().ok(),
            (None, None) => None,
        }
    }
}

impl fmt::Display for ColumnSel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ColumnSel::Name(n) => write!(f, "\"{n}\""),
            ColumnSel::Index(i) => write!(f, "{i}"),
        }
    }
}

impl Table {
    /// Number of samples per column.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// `true` if there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The available columns, listed as `0 "t", 1 "acc"` (or `0, 1` without a header).
    pub fn describe_columns(&self) -> String {
        if self.has_header {
            super::shown_list(
                self.names
                    .iter()
                    .enumerate()
                    .map(|(i, n)| format!("{i} \"{}\"", super::shown(n))),
            )
        } else if self.names.len() <= 1 {
            "0 (the only column)".to_string()
        } else {
            format!("indices 0 to {}", self.names.len() - 1)
        }
    }

    /// Index of a column by name: exact match first, then case-insensitive.
    pub fn find(&self, name: &str) -> Option<usize> {
        if !self.has_header {
            return None;
        }
        self.names
            .iter()
            .position(|n| n == name)
            .or_else(|| self.names.iter().position(|n| n.eq_ignore_ascii_case(name)))
    }

    /// Resolves a selection, or the default rule of the module docs for `None`.
    pub fn resolve(&self, sel: Option<&ColumnSel>) -> Result<usize, IoError> {
        let unknown = |column: String| IoError::UnknownColumn {
            path: self.path.clone(),
            column,
            available: self.describe_columns(),
        };
        match sel {
            Some(ColumnSel::Index(i)) => {
                if *i < self.columns.len() {
                    Ok(*i)
                } else {
                    Err(unknown(format!("index {i}")))
                }
            }
            Some(ColumnSel::Name(n)) => {
                // a matrix variable `n` (columns `n/0`, …) is not matched
                // case-insensitively by another variable's name
                let prefix = format!("{n}/");
                let exact = self.has_header && self.names.iter().any(|c| c == n);
                if !exact && self.has_header && self.names.iter().any(|c| c.starts_with(&prefix)) {
                    return Err(self.not_found(n, unknown));
                }
                self.find(n)
                    .or_else(|| self.find_in_variable(n))
                    .map_or_else(|| Err(self.not_found(n, unknown)), Ok)
            }
            None => {
                if self.columns.len() == 1 {
                    return Ok(0);
                }
                if let Some(i) = self.find("acc") {
                    return Ok(i);
                }
                if self.has_header {
                    let candidates: Vec<usize> = (0..self.names.len())
                        .filter(|&i| !is_aux_name(&self.names[i]))
                        .collect();
                    if candidates.len() == 1 {
                        return Ok(candidates[0]);
                    }
                }
                Err(IoError::AmbiguousColumn {
                    path: self.path.clone(),
                    count: self.columns.len(),
                    available: self.describe_columns(),
                })
            }
        }
    }

    /// `V/0` of a variable `V` that is a single column (so `--variable V
    /// --column 0` works for vectors as well as matrices).
    fn find_in_variable(&self, name: &str) -> Option<usize> {
        let (v, c) = name.rsplit_once('/')?;
        (c == "0").then(|| self.find(v)).flatten()
    }

    /// The error for a name no column has: a prefix `NAME/` of several
    /// columns (a matrix variable, a TDMS group) says so.
    fn not_found(&self, name: &str, unknown: impl Fn(String) -> IoError) -> IoError {
        let prefix = format!("{name}/");
        let within: Vec<&String> = self
            .names
            .iter()
            .filter(|c| {
                c.get(..prefix.len())
                    .is_some_and(|p| p.eq_ignore_ascii_case(&prefix))
            })
            .collect();
        match (within.first(), within.last()) {
            (Some(first), Some(last)) if self.has_header => IoError::MatrixVariable {
                path: self.path.clone(),
                variable: super::shown(name),
                count: within.len(),
                first: super::shown(first),
                last: super::shown(last),
            },
            _ => unknown(format!("\"{name}\"")),
        }
    }

    /// A column by selection (checked finite), as a slice.
    pub fn column(&self, sel: &ColumnSel) -> Result<&[f64], IoError> {
        let i = self.resolve(Some(sel))?;
        self.check_finite(i)?;
        Ok(&self.columns[i])
    }

    fn column_label(&self, i: usize) -> String {
        if self.has_header {
            format!("\"{}\" (index {i})", super::shown(&self.names[i]))
        } else {
            format!("{i}")
        }
    }

    fn check_finite(&self, i: usize) -> Result<(), IoError> {
        if let Some((index, &value)) = self.columns[i]
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite())
        {
            return Err(IoError::NonFinite {
                path: self.path.clone(),
                column: self.column_label(i),
                index,
                value,
            });
        }
        Ok(())
    }

    /// Selects one column (see the module docs for the default rule) and
    /// attaches the `t`/`angle_deg` columns when present.
    pub fn into_signal(mut self, sel: Option<&ColumnSel>) -> Result<Signal, IoError> {
        if self.is_empty() {
            return Err(IoError::Empty { path: self.path });
        }
        let index = self.resolve(sel)?;
        self.check_finite(index)?;
        let t_idx = if self.has_header {
            self.names
                .iter()
                .position(|n| n.eq_ignore_ascii_case("t") || n.eq_ignore_ascii_case("time"))
                .filter(|&i| i != index)
        } else {
            None
        };
        let a_idx = if self.has_header {
            self.find("angle_deg").filter(|&i| i != index)
        } else {
            None
        };
        for i in [t_idx, a_idx].into_iter().flatten() {
            self.check_finite(i)?;
        }
        let t = t_idx.map(|i| std::mem::take(&mut self.columns[i]));
        let angle_deg = a_idx.map(|i| std::mem::take(&mut self.columns[i]));
        let values = std::mem::take(&mut self.columns[index]);
        Ok(Signal {
            name: self.names[index].clone(),
            path: self.path,
            format: self.format,
            values,
            index,
            columns: self.names,
            t,
            angle_deg,
            sample_rate: self.sample_rate,
        })
    }
}

/// `t`, `time` or `angle_deg` (any case): a column that is not the signal.
pub(crate) fn is_aux_name(n: &str) -> bool {
    n.eq_ignore_ascii_case("t")
        || n.eq_ignore_ascii_case("time")
        || n.eq_ignore_ascii_case("angle_deg")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_sel_parses_digits_as_index() {
        assert_eq!("3".parse::<ColumnSel>().unwrap(), ColumnSel::Index(3));
        assert_eq!(
            "acc".parse::<ColumnSel>().unwrap(),
            ColumnSel::Name("acc".into())
        );
        assert_eq!(
            "x1".parse::<ColumnSel>().unwrap(),
            ColumnSel::Name("x1".into())
        );
    }
}
