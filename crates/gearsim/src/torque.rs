//! Reading (and writing) torque channels: OpenFAST `.out` (text), OpenFAST
//! `.outb` (binary) and CSV.
//!
//! # OpenFAST binary layout (little-endian, as OpenFAST writes it)
//!
//! ```text
//! i16  FileFmtID        1 = with time, 2 = without time, 3 = without time and
//!                       uncompressed (f64 data), 4 = like 2 with channel-name length
//! i16  LenName          only for FileFmtID 4 (else 10)
//! i32  NumOutChans      channels without time
//! i32  NT               time steps
//! f64  TimeScl, TimeOff (FileFmtID 1)  |  f64 TimeOut1, TimeIncr (otherwise)
//! f32  ColScl[NumOutChans], f32 ColOff[NumOutChans]   (not for FileFmtID 3)
//! i32  LenDesc, u8 DescStr[LenDesc]
//! u8   ChanName[(NumOutChans+1) · LenName]  (time first), ChanUnit[same] ("(kN-m)")
//! i32  PackedTime[NT]   (FileFmtID 1 only; time = (packed − TimeOff)/TimeScl)
//! i16  PackedData[NT · NumOutChans], row by row (f64 for FileFmtID 3);
//!      value = (packed − ColOff)/ColScl
//! ```
//!
//! (Read from the description of the format in OpenFAST's `WrBinFAST` and the
//! NREL readers `ReadFASTbinary.m` / `openfast_toolbox`; this is an
//! independent implementation.)
//!
//! # OpenFAST text layout
//!
//! Free description lines, then a header line whose first field is `Time`,
//! then a units line of `(unit)` fields, then whitespace-separated numbers.
//!
//! # CSV
//!
//! Comma-separated (semicolon and tab accepted), an optional header line,
//! `#` comment lines. A unit may be given in the header as `name (unit)` or
//! `name [unit]`; without one, torque is taken as N m.
//!
//! # Channel choice and units
//!
//! Without an explicit column the first of `HSShftTq`, `GenTq`, `HSSTorque`,
//! `hss_torque`, `torque` (case-insensitive) is used. Units `N-m`, `kN-m`,
//! `MN-m` (any of `-`, `·`, `*`, `.` or none between) are converted to N m;
//! another unit on the torque channel is an error.
use crate::error::GearsimError;
use crate::load::TorqueSeries;
use std::path::{Path, PathBuf};

/// Channels of a time-series file.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelTable {
    /// Channel names (without the time channel).
    pub names: Vec<String>,
    /// Channel units as written (may be empty).
    pub units: Vec<String>,
    /// Channel data, one vector per channel.
    pub columns: Vec<Vec<f64>>,
    /// The time channel, if the file has one.
    pub time: Option<Vec<f64>>,
}

/// The file kinds understood.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TorqueFileKind {
    /// OpenFAST text output (`.out`).
    OpenFastText,
    /// OpenFAST binary output (`.outb`).
    OpenFastBinary,
    /// Comma-separated values (`.csv`, `.txt`).
    Csv,
}

impl TorqueFileKind {
    /// The kind from the file extension.
    pub fn from_path(path: &Path) -> Result<Self, GearsimError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "out" => Ok(TorqueFileKind::OpenFastText),
            "outb" => Ok(TorqueFileKind::OpenFastBinary),
            "csv" | "txt" => Ok(TorqueFileKind::Csv),
            _ => Err(file_err(
                path,
                "the extension must be .out (OpenFAST text), .outb (OpenFAST binary) or .csv",
            )),
        }
    }
}

/// How a piece of the file (a value, a channel name, a unit) appears in an
/// error message: control characters escaped, at most 40 characters (then
/// `…`), so the message stays one readable line whatever the file holds.
fn shown(s: &str) -> String {
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i == 40 {
            out.push('…');
            break;
        }
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

/// The channel names for an error message: the first 8, then `and N more`.
fn shown_names(names: &[String]) -> String {
    let mut s = names
        .iter()
        .take(8)
        .map(|n| shown(n))
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > 8 {
        s.push_str(&format!(" and {} more", names.len() - 8));
    }
    s
}

fn file_err(path: &Path, reason: impl Into<String>) -> GearsimError {
    GearsimError::TorqueFile {
        path: PathBuf::from(path),
        reason: reason.into(),
    }
}

/// Reads all channels of a torque file of any supported kind.
pub fn read_channels(path: &Path) -> Result<ChannelTable, GearsimError> {
    match TorqueFileKind::from_path(path)? {
        TorqueFileKind::OpenFastText => read_openfast_text(path),
        TorqueFileKind::OpenFastBinary => read_openfast_binary(path),
        TorqueFileKind::Csv => read_csv(path),
    }
}

/// Reads the torque channel `column` (name or 0-based index among the
/// non-time channels; `None`: the default channel names) in N m.
pub fn read_torque(path: &Path, column: Option<&str>) -> Result<TorqueSeries, GearsimError> {
    let table = read_channels(path)?;
    let idx = select_channel(&table, column).map_err(|r| file_err(path, r))?;
    let factor = torque_unit_factor(&table.units[idx]).ok_or_else(|| {
        file_err(
            path,
            format!(
                "channel '{}' has unit '{}', which is not a torque unit (N-m, kN-m or MN-m)",
                shown(&table.names[idx]),
                shown(&table.units[idx])
            ),
        )
    })?;
    let values: Vec<f64> = table.columns[idx].iter().map(|v| v * factor).collect();
    if values.is_empty() {
        return Err(file_err(path, "the file has no data rows"));
    }
    if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(file_err(
            path,
            format!(
                "row {} of channel '{}' is not a finite number ({v})",
                i + 1,
                shown(&table.names[idx])
            ),
        ));
    }
    let dt = table.time.as_ref().map_or(f64::NAN, |t| uniform_step(t));
    Ok(TorqueSeries { dt, values })
}

/// The sample time of a uniform time axis, or NaN if it is not uniform.
fn uniform_step(t: &[f64]) -> f64 {
    if t.len() < 2 {
        return f64::NAN;
    }
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    let ok = dt > 0.0
        && t.windows(2)
            .all(|w| ((w[1] - w[0]) - dt).abs() <= 1e-3 * dt);
    if ok {
        dt
    } else {
        f64::NAN
    }
}

const DEFAULT_CHANNELS: [&str; 5] = ["hsshfttq", "gentq", "hsstorque", "hss_torque", "torque"];

fn select_channel(table: &ChannelTable, column: Option<&str>) -> Result<usize, String> {
    let list = || shown_names(&table.names);
    match column {
        Some(c) => {
            if let Some(i) = table
                .names
                .iter()
                .position(|n| n.eq_ignore_ascii_case(c.trim()))
            {
                return Ok(i);
            }
            if let Ok(i) = c.trim().parse::<usize>() {
                if i < table.names.len() {
                    return Ok(i);
                }
                return Err(format!(
                    "column index {i} is out of range (the file has {} channels besides time: {})",
                    table.names.len(),
                    list()
                ));
            }
            Err(format!(
                "there is no channel named '{}' (channels: {})",
                shown(c),
                list()
            ))
        }
        None => {
            for d in DEFAULT_CHANNELS {
                if let Some(i) = table.names.iter().position(|n| n.eq_ignore_ascii_case(d)) {
                    return Ok(i);
                }
            }
            if table.names.len() == 1 {
                return Ok(0);
            }
            Err(format!(
                "no torque channel (HSShftTq, GenTq, torque) was found; choose one with a column name (channels: {})",
                list()
            ))
        }
    }
}

/// Factor from a torque unit to N m (`None` if it is not a torque unit).
pub fn torque_unit_factor(unit: &str) -> Option<f64> {
    let u: String = unit
        .chars()
        .filter(|c| !matches!(c, '(' | ')' | '[' | ']' | ' ' | '-' | '·' | '*' | '.' | '_'))
        .collect::<String>()
        .to_ascii_lowercase();
    match u.as_str() {
        "" | "nm" => Some(1.0),
        "knm" => Some(1e3),
        "mnm" => Some(1e6),
        _ => None,
    }
}

fn is_time_name(n: &str) -> bool {
    matches!(n.to_ascii_lowercase().as_str(), "time" | "t")
}

fn read_text(path: &Path) -> Result<String, GearsimError> {
    std::fs::read_to_string(path)
        .map_err(|e| file_err(path, format!("it cannot be read as text ({e})")))
}

/// Reads an OpenFAST text output file.
pub fn read_openfast_text(path: &Path) -> Result<ChannelTable, GearsimError> {
    let text = read_text(path)?;
    let lines: Vec<&str> = text.lines().collect();
    let h = lines
        .iter()
        .position(|l| {
            l.split_whitespace()
                .next()
                .is_some_and(|w| w.eq_ignore_ascii_case("time"))
        })
        .ok_or_else(|| {
            file_err(
                path,
                "no channel header line starting with 'Time' was found",
            )
        })?;
    let header: Vec<String> = lines[h].split_whitespace().map(str::to_string).collect();
    let mut first_data = h + 1;
    let mut units: Vec<String> = vec![String::new(); header.len()];
    if let Some(ul) = lines.get(h + 1) {
        if ul.trim_start().starts_with('(') || ul.trim_start().starts_with('[') {
            let u: Vec<String> = ul.split_whitespace().map(|s| s.to_string()).collect();
            if u.len() != header.len() {
                return Err(file_err(
                    path,
                    format!(
                        "the units line has {} fields but the header has {} channels",
                        u.len(),
                        header.len()
                    ),
                ));
            }
            units = u;
            first_data = h + 2;
        }
    }
    let ncol = header.len();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); ncol];
    for (ln, line) in lines.iter().enumerate().skip(first_data) {
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.len() != ncol {
            return Err(file_err(
                path,
                format!(
                    "line {} has {} values but the header has {ncol} channels",
                    ln + 1,
                    fields.len()
                ),
            ));
        }
        for (c, f) in fields.iter().enumerate() {
            let v: f64 = f.parse().map_err(|_| {
                file_err(
                    path,
                    format!(
                        "line {} has a value '{}' that is not a number",
                        ln + 1,
                        shown(f)
                    ),
                )
            })?;
            cols[c].push(v);
        }
    }
    split_time(path, header, units, cols)
}

fn split_time(
    path: &Path,
    mut names: Vec<String>,
    mut units: Vec<String>,
    mut cols: Vec<Vec<f64>>,
) -> Result<ChannelTable, GearsimError> {
    if cols.first().is_none_or(|c| c.is_empty()) {
        return Err(file_err(path, "the file has no data rows"));
    }
    let time = match names.iter().position(|n| is_time_name(n)) {
        Some(i) => {
            names.remove(i);
            units.remove(i);
            Some(cols.remove(i))
        }
        None => None,
    };
    if names.is_empty() {
        return Err(file_err(path, "the file has no channel besides time"));
    }
    Ok(ChannelTable {
        names,
        units,
        columns: cols,
        time,
    })
}

/// Reads a CSV file (see the module docs).
pub fn read_csv(path: &Path) -> Result<ChannelTable, GearsimError> {
    let text = read_text(path)?;
    let mut rows = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (ln0, first) = rows
        .next()
        .ok_or_else(|| file_err(path, "the file has no data rows"))?;
    let sep = if first.contains(',') {
        ','
    } else if first.contains(';') {
        ';'
    } else {
        '\t'
    };
    let split = |l: &str| {
        l.split(sep)
            .map(|s| s.trim().to_string())
            .collect::<Vec<_>>()
    };
    let f0 = split(first);
    let header = f0.iter().any(|s| s.parse::<f64>().is_err());
    let (names, units): (Vec<String>, Vec<String>) = if header {
        f0.iter().map(|s| split_name_unit(s)).unzip()
    } else {
        (
            (0..f0.len()).map(|i| format!("column{i}")).collect(),
            vec![String::new(); f0.len()],
        )
    };
    let ncol = names.len();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); ncol];
    let mut push_row = |ln: usize, fields: Vec<String>| -> Result<(), GearsimError> {
        if fields.len() != ncol {
            return Err(file_err(
                path,
                format!(
                    "line {} has {} values but the first line has {ncol}",
                    ln + 1,
                    fields.len()
                ),
            ));
        }
        for (c, f) in fields.iter().enumerate() {
            let v: f64 = f.parse().map_err(|_| {
                file_err(
                    path,
                    format!(
                        "line {} has a value '{}' that is not a number",
                        ln + 1,
                        shown(f)
                    ),
                )
            })?;
            cols[c].push(v);
        }
        Ok(())
    };
    if !header {
        push_row(ln0, f0)?;
    }
    for (ln, l) in rows {
        push_row(ln, split(l))?;
    }
    split_time(path, names, units, cols)
}

fn split_name_unit(s: &str) -> (String, String) {
    for (open, close) in [('(', ')'), ('[', ']')] {
        if let (Some(a), true) = (s.find(open), s.ends_with(close)) {
            return (s[..a].trim().to_string(), s[a..].to_string());
        }
    }
    (s.trim().to_string(), String::new())
}

/// Binary format variants of OpenFAST (`FileFmtID`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutbFormat {
    /// 1: int16 channels, int32 packed time.
    WithTime,
    /// 2: int16 channels, start time and increment.
    WithoutTime,
    /// 3: float64 channels, start time and increment.
    NoCompressWithoutTime,
    /// 4: like 2, with the channel-name length in the header.
    ChanLenIn,
}

impl OutbFormat {
    fn id(self) -> i16 {
        match self {
            OutbFormat::WithTime => 1,
            OutbFormat::WithoutTime => 2,
            OutbFormat::NoCompressWithoutTime => 3,
            OutbFormat::ChanLenIn => 4,
        }
    }
    fn from_id(id: i16) -> Option<Self> {
        match id {
            1 => Some(OutbFormat::WithTime),
            2 => Some(OutbFormat::WithoutTime),
            3 => Some(OutbFormat::NoCompressWithoutTime),
            4 => Some(OutbFormat::ChanLenIn),
            _ => None,
        }
    }
}

struct Cursor<'a> {
    buf: &'a [u8],
    pos: usize,
    path: &'a Path,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], GearsimError> {
        if self.pos + n > self.buf.len() {
            return Err(file_err(
                self.path,
                format!("the file is truncated (it ends inside the {what})"),
            ));
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn i16(&mut self, what: &str) -> Result<i16, GearsimError> {
        Ok(i16::from_le_bytes(
            self.take(2, what)?.try_into().unwrap_or([0; 2]),
        ))
    }
    fn i32(&mut self, what: &str) -> Result<i32, GearsimError> {
        Ok(i32::from_le_bytes(
            self.take(4, what)?.try_into().unwrap_or([0; 4]),
        ))
    }
    fn f32(&mut self, what: &str) -> Result<f32, GearsimError> {
        Ok(f32::from_le_bytes(
            self.take(4, what)?.try_into().unwrap_or([0; 4]),
        ))
    }
    fn f64(&mut self, what: &str) -> Result<f64, GearsimError> {
        Ok(f64::from_le_bytes(
            self.take(8, what)?.try_into().unwrap_or([0; 8]),
        ))
    }
    fn text(&mut self, n: usize, what: &str) -> Result<String, GearsimError> {
        Ok(String::from_utf8_lossy(self.take(n, what)?)
            .trim()
            .to_string())
    }
}

/// Reads an OpenFAST binary output file (all four `FileFmtID` variants).
pub fn read_openfast_binary(path: &Path) -> Result<ChannelTable, GearsimError> {
    let buf =
        std::fs::read(path).map_err(|e| file_err(path, format!("it cannot be read ({e})")))?;
    let mut c = Cursor {
        buf: &buf,
        pos: 0,
        path,
    };
    let id = c.i16("file format id")?;
    let fmt = OutbFormat::from_id(id).ok_or_else(|| {
        file_err(
            path,
            format!("the file format id {id} is not an OpenFAST binary format (1 to 4)"),
        )
    })?;
    let len_name = if fmt == OutbFormat::ChanLenIn {
        let l = c.i16("channel-name length")?;
        if l <= 0 {
            return Err(file_err(
                path,
                format!("the channel-name length {l} is not positive"),
            ));
        }
        l as usize
    } else {
        10
    };
    let nch = c.i32("channel count")?;
    let nt = c.i32("time-step count")?;
    if nch <= 0 || nt < 0 {
        return Err(file_err(
            path,
            format!("the header claims {nch} channels and {nt} time steps"),
        ));
    }
    let (nch, nt) = (nch as usize, nt as usize);
    // every count is checked against the bytes left before anything of
    // that size is allocated (a damaged header must not exhaust memory)
    let per_channel = 2 * len_name
        + if fmt == OutbFormat::NoCompressWithoutTime {
            0
        } else {
            8
        };
    let left = buf.len().saturating_sub(c.pos + 16);
    if nch.checked_mul(per_channel).is_none_or(|b| b > left) {
        return Err(file_err(
            path,
            format!(
                "the file is truncated or damaged: its header claims {nch} channels, more than its {} bytes can describe",
                buf.len()
            ),
        ));
    }
    let (t_a, t_b) = (c.f64("time header")?, c.f64("time header")?);
    let (scl, off): (Vec<f64>, Vec<f64>) = if fmt == OutbFormat::NoCompressWithoutTime {
        (vec![1.0; nch], vec![0.0; nch])
    } else {
        let mut s = Vec::with_capacity(nch);
        for _ in 0..nch {
            s.push(c.f32("channel scales")? as f64);
        }
        let mut o = Vec::with_capacity(nch);
        for _ in 0..nch {
            o.push(c.f32("channel offsets")? as f64);
        }
        (s, o)
    };
    let len_desc = c.i32("description length")?;
    if len_desc < 0 {
        return Err(file_err(
            path,
            format!("the description length {len_desc} is negative"),
        ));
    }
    c.take(len_desc as usize, "description")?;
    let mut names = Vec::with_capacity(nch + 1);
    for _ in 0..=nch {
        names.push(c.text(len_name, "channel names")?);
    }
    let mut units = Vec::with_capacity(nch + 1);
    for _ in 0..=nch {
        units.push(c.text(len_name, "channel units")?);
    }
    // Size check before reading the data.
    let time_bytes = if fmt == OutbFormat::WithTime {
        4 * nt
    } else {
        0
    };
    let val_bytes = if fmt == OutbFormat::NoCompressWithoutTime {
        8
    } else {
        2
    };
    let expected = nt
        .checked_mul(nch)
        .and_then(|v| v.checked_mul(val_bytes))
        .and_then(|v| v.checked_add(time_bytes))
        .and_then(|v| v.checked_add(c.pos));
    if expected != Some(buf.len()) {
        let expected = expected.map_or_else(|| "more".to_string(), |e| e.to_string());
        return Err(file_err(
            path,
            format!(
                "the file has {} bytes but its header announces {expected} ({nch} channels, {nt} steps)",
                buf.len()
            ),
        ));
    }
    let time: Vec<f64> = if fmt == OutbFormat::WithTime {
        if t_a == 0.0 {
            return Err(file_err(path, "the time scale factor is zero"));
        }
        let mut t = Vec::with_capacity(nt);
        for _ in 0..nt {
            t.push((c.i32("packed time")? as f64 - t_b) / t_a);
        }
        t
    } else {
        (0..nt).map(|i| t_a + t_b * i as f64).collect()
    };
    let mut cols: Vec<Vec<f64>> = vec![Vec::with_capacity(nt); nch];
    for _ in 0..nt {
        for (j, col) in cols.iter_mut().enumerate() {
            let v = if fmt == OutbFormat::NoCompressWithoutTime {
                c.f64("channel data")?
            } else {
                let p = c.i16("channel data")? as f64;
                if scl[j] == 0.0 || scl[j].is_nan() {
                    // OpenFAST writes scale NaN/0 for a constant-zero channel.
                    0.0
                } else {
                    (p - off[j]) / scl[j]
                }
            };
            col.push(v);
        }
    }
    if nt == 0 {
        return Err(file_err(path, "the file has no data rows"));
    }
    let time_name = names.remove(0);
    units.remove(0);
    let _ = time_name;
    Ok(ChannelTable {
        names,
        units,
        columns: cols,
        time: Some(time),
    })
}

/// Writes an OpenFAST binary output file: `time` plus `channels` (one vector
/// each), with `names`/`units` for the channels (units written as `(unit)`).
/// The int16 variants pack each channel onto the full int16 range as
/// OpenFAST does (`ColScl = 65535/(max − min)`, `ColOff = −32768 − min·ColScl`),
/// so values come back to within `(max − min)/65535`.
pub fn write_openfast_binary(
    path: &Path,
    format: OutbFormat,
    time: &[f64],
    names: &[&str],
    units: &[&str],
    channels: &[Vec<f64>],
) -> Result<(), GearsimError> {
    let nch = channels.len();
    let nt = time.len();
    if names.len() != nch || units.len() != nch || channels.iter().any(|c| c.len() != nt) || nt < 2
    {
        return Err(GearsimError::InvalidParameter(
            "write_openfast_binary needs one name, one unit and one column of the time length (at least 2) per channel".into(),
        ));
    }
    let len_name = if format == OutbFormat::ChanLenIn {
        20
    } else {
        10
    };
    let mut b: Vec<u8> = Vec::new();
    b.extend_from_slice(&format.id().to_le_bytes());
    if format == OutbFormat::ChanLenIn {
        b.extend_from_slice(&(len_name as i16).to_le_bytes());
    }
    b.extend_from_slice(&(nch as i32).to_le_bytes());
    b.extend_from_slice(&(nt as i32).to_le_bytes());
    let (t_min, t_max) = (time[0], time[nt - 1]);
    let (time_scl, time_off) = {
        let range = (t_max - t_min).max(1e-300);
        let s = 2_147_483_646.0 / range;
        (s, -2_147_483_647.0 - t_min * s)
    };
    if format == OutbFormat::WithTime {
        b.extend_from_slice(&time_scl.to_le_bytes());
        b.extend_from_slice(&time_off.to_le_bytes());
    } else {
        b.extend_from_slice(&t_min.to_le_bytes());
        b.extend_from_slice(&((t_max - t_min) / (nt - 1) as f64).to_le_bytes());
    }
    let mut scl = vec![1.0f32; nch];
    let mut off = vec![0.0f32; nch];
    if format != OutbFormat::NoCompressWithoutTime {
        for (j, col) in channels.iter().enumerate() {
            let mn = col.iter().cloned().fold(f64::INFINITY, f64::min);
            let mx = col.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let s = if mx > mn { 65535.0 / (mx - mn) } else { 1.0 };
            scl[j] = s as f32;
            off[j] = (-32768.0 - mn * s) as f32;
        }
        for s in &scl {
            b.extend_from_slice(&s.to_le_bytes());
        }
        for o in &off {
            b.extend_from_slice(&o.to_le_bytes());
        }
    }
    let desc = b"Written by gearsim";
    b.extend_from_slice(&(desc.len() as i32).to_le_bytes());
    b.extend_from_slice(desc);
    let pad = |s: &str| {
        let mut v: Vec<u8> = s.bytes().take(len_name).collect();
        v.resize(len_name, b' ');
        v
    };
    b.extend(pad("Time"));
    for n in names {
        b.extend(pad(n));
    }
    b.extend(pad("(s)"));
    for u in units {
        b.extend(pad(&format!("({u})")));
    }
    if format == OutbFormat::WithTime {
        for &t in time {
            let p = (t * time_scl + time_off)
                .round()
                .clamp(i32::MIN as f64, i32::MAX as f64) as i32;
            b.extend_from_slice(&p.to_le_bytes());
        }
    }
    for i in 0..nt {
        for (j, col) in channels.iter().enumerate() {
            if format == OutbFormat::NoCompressWithoutTime {
                b.extend_from_slice(&col[i].to_le_bytes());
            } else {
                let p = (col[i] * scl[j] as f64 + off[j] as f64)
                    .round()
                    .clamp(-32768.0, 32767.0) as i16;
                b.extend_from_slice(&p.to_le_bytes());
            }
        }
    }
    std::fs::write(path, b).map_err(|e| file_err(path, format!("it cannot be written ({e})")))
}

/// Writes an OpenFAST-style text output file (tab separated, units line).
pub fn write_openfast_text(
    path: &Path,
    time: &[f64],
    names: &[&str],
    units: &[&str],
    channels: &[Vec<f64>],
) -> Result<(), GearsimError> {
    use std::fmt::Write as _;
    if names.len() != channels.len()
        || units.len() != channels.len()
        || channels.iter().any(|c| c.len() != time.len())
    {
        return Err(GearsimError::InvalidParameter(
            "write_openfast_text needs one name, one unit and one column of the time length per channel".into(),
        ));
    }
    let mut s =
        String::from("\nPredictions were generated by gearsim\n\nSynthetic torque record\n\n");
    s.push_str("Time");
    for n in names {
        let _ = write!(s, "\t{n}");
    }
    s.push_str("\n(s)");
    for u in units {
        let _ = write!(s, "\t({u})");
    }
    s.push('\n');
    for (i, t) in time.iter().enumerate() {
        let _ = write!(s, "{t:.6e}");
        for c in channels {
            let _ = write!(s, "\t{:.9e}", c[i]);
        }
        s.push('\n');
    }
    std::fs::write(path, s).map_err(|e| file_err(path, format!("it cannot be written ({e})")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units() {
        assert_eq!(torque_unit_factor("(kN-m)"), Some(1e3));
        assert_eq!(torque_unit_factor("(kN·m)"), Some(1e3));
        assert_eq!(torque_unit_factor("[N*m]"), Some(1.0));
        assert_eq!(torque_unit_factor("Nm"), Some(1.0));
        assert_eq!(torque_unit_factor("(MN-m)"), Some(1e6));
        assert_eq!(torque_unit_factor("(rpm)"), None);
    }

    #[test]
    fn name_unit_split() {
        assert_eq!(
            split_name_unit("HSShftTq (kN-m)"),
            ("HSShftTq".into(), "(kN-m)".into())
        );
        assert_eq!(
            split_name_unit("torque[N-m]"),
            ("torque".into(), "[N-m]".into())
        );
        assert_eq!(split_name_unit("torque"), ("torque".into(), String::new()));
    }

    #[test]
    fn uniform_steps() {
        assert!((uniform_step(&[0.0, 0.5, 1.0]) - 0.5).abs() < 1e-15);
        assert!(uniform_step(&[0.0, 0.5, 2.0]).is_nan());
    }
}
