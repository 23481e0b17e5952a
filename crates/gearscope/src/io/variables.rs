//! Named arrays to a [`Table`]: the column rule shared by the MAT readers
//! (level 5 and v7.3/HDF5), see "Named variables" in the [module docs](super).
//!
//! * Axes of length 1 are squeezed. A vector is one column named after the
//!   variable; a matrix has its **longer axis as time** (as for NPY) and one
//!   column per index of the shorter axis, named `NAME/0`, `NAME/1`, …
//! * The table holds the vectors and matrices whose time axis has the
//!   greatest length `n` of the file; shorter ones (and arrays of three or
//!   more dimensions, and empty ones) are not columns.
//! * A scalar named `fs` (any case) is the sample rate in Hz, a scalar named
//!   `dt` the sample interval in seconds; when both are there they must agree.
//!
//! What it may touch: memory only.

use std::path::Path;

use super::{shown, shown_list, Format, IoError, Table};

/// One named numeric array as a reader found it.
pub(super) struct Variable {
    /// The variable's name.
    pub name: String,
    /// Its dimensions.
    pub dims: Vec<usize>,
    /// Its elements, in column-major order when `col_major`, else row-major.
    pub data: Vec<f64>,
    /// `true` for column-major (MATLAB, Fortran) element order.
    pub col_major: bool,
}

/// Dimensions as `[a, b, c]`, the first 8 of a longer list followed by `…`.
pub(super) fn shown_dims<T: std::fmt::Display>(dims: &[T]) -> String {
    let mut s: Vec<String> = dims.iter().take(8).map(|d| d.to_string()).collect();
    if dims.len() > 8 {
        s.push("…".into());
    }
    format!("[{}]", s.join(", "))
}

/// Builds the table of `vars` with the rule of the module docs.
pub(super) fn table_from_variables(
    path: &Path,
    format: Format,
    vars: Vec<Variable>,
) -> Result<Table, IoError> {
    let malformed = |reason: String| IoError::Malformed {
        path: path.to_path_buf(),
        format,
        reason,
    };
    let mut fs: Option<(f64, &'static str)> = None;
    let mut dt: Option<f64> = None;
    // (name, columns) of every vector or matrix
    let mut arrays: Vec<(String, Vec<Vec<f64>>, bool)> = Vec::new();
    let mut found = Vec::new();
    for v in vars {
        found.push(shown(&v.name));
        // checked: a product that wraps could equal the element count (a
        // MAT matrix of dimensions [-1, -1], which matfile reads as
        // [2^64 - 1, 2^64 - 1], holding 1 element) and size the strides below
        let Some(count) = v.dims.iter().try_fold(1usize, |acc, &d| acc.checked_mul(d)) else {
            return Err(malformed(format!(
                "variable \"{}\" declares dimensions {} whose product exceeds 2^64",
                shown(&v.name),
                shown_dims(&v.dims)
            )));
        };
        if count != v.data.len() {
            return Err(malformed(format!(
                "variable \"{}\" declares {count} elements but holds {}",
                shown(&v.name),
                v.data.len()
            )));
        }
        if count == 0 {
            continue;
        }
        // the axes longer than 1, with their strides in `data`
        let mut strides = Vec::with_capacity(v.dims.len());
        let mut s = 1usize;
        if v.col_major {
            for &d in &v.dims {
                strides.push(s);
                s *= d;
            }
        } else {
            for &d in v.dims.iter().rev() {
                strides.push(s);
                s *= d;
            }
            strides.reverse();
        }
        let axes: Vec<(usize, usize)> = v
            .dims
            .iter()
            .zip(&strides)
            .filter(|(&d, _)| d > 1)
            .map(|(&d, &s)| (d, s))
            .collect();
        match axes.len() {
            0 => {
                let x = v.data[0];
                if v.name.eq_ignore_ascii_case("fs") {
                    if !(x > 0.0 && x.is_finite()) {
                        return Err(malformed(format!(
                            "variable \"{}\" (the sample rate) is {x}; it must be a positive number of Hz",
                            shown(&v.name)
                        )));
                    }
                    fs = Some((x, "fs"));
                } else if v.name.eq_ignore_ascii_case("dt") {
                    if !(x > 0.0 && x.is_finite()) {
                        return Err(malformed(format!(
                            "variable \"{}\" (the sample interval) is {x}; it must be a positive number of seconds",
                            shown(&v.name)
                        )));
                    }
                    dt = Some(x);
                }
            }
            1 => arrays.push((v.name, vec![v.data], false)),
            2 => {
                let ((a, sa), (b, sb)) = (axes[0], axes[1]);
                // time along the longer axis (the first one on a tie, as NPY)
                let ((n, st), (k, sk)) = if a >= b {
                    ((a, sa), (b, sb))
                } else {
                    ((b, sb), (a, sa))
                };
                let cols = (0..k)
                    .map(|j| (0..n).map(|i| v.data[i * st + j * sk]).collect())
                    .collect();
                arrays.push((v.name, cols, true));
            }
            _ => {}
        }
    }
    let n = arrays
        .iter()
        .map(|(_, c, _)| c[0].len())
        .max()
        .ok_or_else(|| {
            malformed(format!(
                "it holds no numeric vector, matrix or channel (numeric variables found: {})",
                if found.is_empty() {
                    "none".to_string()
                } else {
                    shown_list(found.clone())
                }
            ))
        })?;
    let mut names = Vec::new();
    let mut columns = Vec::new();
    for (name, cols, matrix) in arrays {
        if cols[0].len() != n {
            continue;
        }
        if matrix {
            for (j, c) in cols.into_iter().enumerate() {
                names.push(format!("{name}/{j}"));
                columns.push(c);
            }
        } else {
            names.push(name);
            columns.extend(cols);
        }
    }
    let sample_rate = match (fs, dt) {
        (Some((f, _)), Some(d)) => {
            if ((f * d) - 1.0).abs() > 1e-9 {
                return Err(malformed(format!(
                    "its variables fs = {f} Hz and dt = {d} s disagree (fs·dt = {})",
                    f * d
                )));
            }
            Some(f)
        }
        (Some((f, _)), None) => Some(f),
        (None, Some(d)) => Some(1.0 / d),
        (None, None) => None,
    };
    Ok(Table {
        path: path.to_path_buf(),
        format,
        names,
        has_header: true,
        columns,
        sample_rate,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn var(name: &str, dims: &[usize], data: &[f64], col_major: bool) -> Variable {
        Variable {
            name: name.into(),
            dims: dims.to_vec(),
            data: data.to_vec(),
            col_major,
        }
    }

    #[test]
    fn dimensions_whose_product_wraps_are_refused() {
        // (2^64 - 1)^2 wraps to 1, the element count
        let e = table_from_variables(
            Path::new("x.mat"),
            Format::Mat,
            vec![var("acc", &[usize::MAX, usize::MAX], &[1.0], true)],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("whose product exceeds 2^64"), "{e}");
    }

    #[test]
    fn matrices_have_the_longer_axis_as_time_in_either_order() {
        // the 3x2 matrix [[1,4],[2,5],[3,6]] in column-major and a 2x3 row-major one
        let t = table_from_variables(
            Path::new("x.mat"),
            Format::Mat,
            vec![
                var("A", &[3, 2], &[1., 2., 3., 4., 5., 6.], true),
                var("B", &[2, 3], &[1., 2., 3., 4., 5., 6.], false),
                var("v", &[1, 3], &[7., 8., 9.], true),
                var("short", &[2, 1], &[1., 2.], true),
                var("fs", &[1, 1], &[50.0], true),
            ],
        )
        .unwrap();
        assert_eq!(t.names, ["A/0", "A/1", "B/0", "B/1", "v"]);
        assert_eq!(t.columns[0], [1., 2., 3.]);
        assert_eq!(t.columns[1], [4., 5., 6.]);
        assert_eq!(t.columns[2], [1., 2., 3.]);
        assert_eq!(t.columns[3], [4., 5., 6.]);
        assert_eq!(t.columns[4], [7., 8., 9.]);
        assert_eq!(t.sample_rate, Some(50.0));
    }

    #[test]
    fn the_rate_variables_are_checked() {
        let p = Path::new("x.mat");
        let x = || var("x", &[4], &[0.; 4], true);
        let t =
            table_from_variables(p, Format::Mat, vec![x(), var("dt", &[1], &[0.5], true)]).unwrap();
        assert_eq!(t.sample_rate, Some(2.0));
        let e = table_from_variables(
            p,
            Format::Mat,
            vec![
                x(),
                var("fs", &[1], &[3.0], true),
                var("dt", &[1], &[0.5], true),
            ],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("fs = 3 Hz and dt = 0.5 s disagree"), "{e}");
        let e = table_from_variables(p, Format::Mat, vec![x(), var("Fs", &[1], &[-1.0], true)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("must be a positive number of Hz"), "{e}");
        let e = table_from_variables(p, Format::Mat, vec![var("fs", &[1], &[1.0], true)])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("holds no numeric vector, matrix or channel (numeric variables found: fs)"),
            "{e}"
        );
        let e = table_from_variables(p, Format::Mat, vec![var("x", &[4], &[0.; 3], true)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("declares 4 elements but holds 3"), "{e}");
    }
}
