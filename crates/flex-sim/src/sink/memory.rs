//! The in-memory recording: [`Series`] (a flat row-major table), [`ChannelLog`] (one per
//! channel) and [`MemorySink`], the sink that keeps every record (for tests, Python and the
//! plots).

use super::*;

/// A growable table of rows of equal width, stored flat row-major (ready for a numpy
/// `(rows, width)` array).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    width: Option<usize>,
    rows: usize,
    data: Vec<f64>,
}

impl Series {
    /// An empty series (usable in `const`/`static` contexts).
    pub const EMPTY: Series = Series {
        width: None,
        rows: 0,
        data: Vec::new(),
    };

    /// Row width (0 before the first row).
    pub fn width(&self) -> usize {
        self.width.unwrap_or(0)
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rows
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.rows == 0
    }

    /// All values, row-major (`len() * width()` of them).
    pub fn as_flat(&self) -> &[f64] {
        &self.data
    }

    /// Row `i`, if it exists.
    pub fn row(&self, i: usize) -> Option<&[f64]> {
        if i >= self.rows {
            return None;
        }
        let w = self.width();
        let start = i.checked_mul(w)?;
        self.data.get(start..start.checked_add(w)?)
    }

    /// Iterates over the rows.
    pub fn rows(&self) -> impl Iterator<Item = &[f64]> + '_ {
        (0..self.rows).map(move |i| self.row(i).unwrap_or(&[]))
    }

    /// Column `j` (entry `j` of every row), if `j < width()`.
    pub fn column(&self, j: usize) -> Option<Vec<f64>> {
        if j >= self.width() {
            return None;
        }
        Some(self.rows().filter_map(|r| r.get(j).copied()).collect())
    }

    /// Appends a row. The first row fixes the width; a later row of another width is a
    /// `DimensionMismatch` named `what`.
    pub fn push(&mut self, what: &'static str, row: &[f64]) -> Result<()> {
        match self.width {
            None => self.width = Some(row.len()),
            Some(w) => crate::error::check_len(what, w, row.len())?,
        }
        self.data.extend_from_slice(row);
        self.rows += 1;
        Ok(())
    }

    /// Reserves room for `rows` more rows of `width` values.
    pub fn reserve(&mut self, rows: usize, width: usize) {
        self.data.reserve(rows.saturating_mul(width));
    }
}

/// All records of one channel, column by column.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ChannelLog {
    t: Vec<f64>,
    fields: [Series; 10],
}

impl ChannelLog {
    /// An empty log (usable in `const`/`static` contexts).
    pub const EMPTY: ChannelLog = ChannelLog {
        t: Vec::new(),
        fields: [Series::EMPTY; 10],
    };

    /// Number of records.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there are no records.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Simulated times \[s\].
    pub fn t(&self) -> &[f64] {
        &self.t
    }

    /// One field as a table of rows.
    pub fn field(&self, field: Field) -> &Series {
        // The array has one entry per `Field`, so `get` always succeeds; the fallback keeps the
        // code free of indexing panics.
        static EMPTY: Series = Series::EMPTY;
        self.fields.get(field_index(field)).unwrap_or(&EMPTY)
    }

    /// Link positions q.
    pub fn q(&self) -> &Series {
        self.field(Field::Q)
    }
    /// Link velocities q̇.
    pub fn dq(&self) -> &Series {
        self.field(Field::Dq)
    }
    /// Motor positions θ.
    pub fn theta(&self) -> &Series {
        self.field(Field::Theta)
    }
    /// Motor velocities θ̇.
    pub fn dtheta(&self) -> &Series {
        self.field(Field::Dtheta)
    }
    /// Motor torques τ.
    pub fn tau(&self) -> &Series {
        self.field(Field::Tau)
    }
    /// Transmission stiffness σ.
    pub fn stiffness(&self) -> &Series {
        self.field(Field::Stiffness)
    }
    /// Joint torque τ_J ([`Field::TauJ`]).
    pub fn tau_j(&self) -> &Series {
        self.field(Field::TauJ)
    }
    /// Joint torque rate τ̇_J ([`Field::DtauJ`]).
    pub fn dtau_j(&self) -> &Series {
        self.field(Field::DtauJ)
    }
    /// Interaction wrenches ([`Field::Wrench`]).
    pub fn wrench(&self) -> &Series {
        self.field(Field::Wrench)
    }
    /// External joint torque τ_ext ([`Field::TauExt`]).
    pub fn tau_ext(&self) -> &Series {
        self.field(Field::TauExt)
    }

    /// Appends a record (its channel is not checked). Field widths must stay constant.
    pub fn push(&mut self, record: &Record<'_>) -> Result<()> {
        for (f, series) in Field::ALL.into_iter().zip(self.fields.iter_mut()) {
            series.push(f.name(), record.field(f))?;
        }
        self.t.push(record.t);
        Ok(())
    }

    /// Reserves room for `rows` more records of the given sizes.
    pub fn reserve(&mut self, rows: usize, dims: SampleDims) {
        self.t.reserve(rows);
        for (f, series) in Field::ALL.into_iter().zip(self.fields.iter_mut()) {
            series.reserve(rows, dims.of(f));
        }
    }
}

fn field_index(field: Field) -> usize {
    match field {
        Field::Q => 0,
        Field::Dq => 1,
        Field::Theta => 2,
        Field::Dtheta => 3,
        Field::Tau => 4,
        Field::Stiffness => 5,
        Field::TauJ => 6,
        Field::DtauJ => 7,
        Field::Wrench => 8,
        Field::TauExt => 9,
    }
}

/// Collects every record into memory, one [`ChannelLog`] per channel (used by tests and by the
/// Python `simulate`, which returns the logs as numpy arrays).
///
/// Recording appends to `Vec`s and therefore allocates now and then (amortized growth). That is
/// acceptable: sinks are called by the runners between integration steps, not on the control
/// hot path. [`MemorySink::reserve`] preallocates when the number of records is known.
/// Values are stored as given (a NaN from a plant's `observe` is kept, unlike
/// [`crate::mcap_sink::McapSink`], which rejects non-finite values).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MemorySink {
    meta: Option<Meta>,
    logs: [ChannelLog; 3],
    finished: bool,
}

impl MemorySink {
    /// An empty sink.
    pub fn new() -> Self {
        MemorySink::default()
    }

    /// Reserves room for `rows` more records of the given sizes on `channel`.
    pub fn reserve(&mut self, channel: Channel, rows: usize, dims: SampleDims) {
        if let Some(log) = self.logs.get_mut(channel.index()) {
            log.reserve(rows, dims);
        }
    }

    /// The metadata given to `begin`, if it was called.
    pub fn meta(&self) -> Option<&Meta> {
        self.meta.as_ref()
    }

    /// The records of one channel.
    pub fn channel(&self, channel: Channel) -> &ChannelLog {
        static EMPTY: ChannelLog = ChannelLog::EMPTY;
        self.logs.get(channel.index()).unwrap_or(&EMPTY)
    }

    /// Whether `finish` was called.
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// The per-channel logs, in the order of [`Channel::ALL`].
    pub fn into_logs(self) -> (Option<Meta>, [ChannelLog; 3]) {
        (self.meta, self.logs)
    }
}

impl Sink for MemorySink {
    fn begin(&mut self, meta: &Meta) -> Result<()> {
        self.meta = Some(meta.clone());
        Ok(())
    }

    fn record(&mut self, record: &Record<'_>) -> Result<()> {
        match self.logs.get_mut(record.channel.index()) {
            Some(log) => log.push(record),
            None => Ok(()),
        }
    }

    fn finish(&mut self) -> Result<()> {
        self.finished = true;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_rows_and_widths() {
        let mut s = Series::default();
        assert!(s.push("q", &[1.0, 2.0]).is_ok());
        assert!(s.push("q", &[3.0, 4.0]).is_ok());
        assert_eq!(s.row(1), Some(&[3.0, 4.0][..]));
        assert_eq!(s.row(2), None);
        assert_eq!(s.column(0), Some(vec![1.0, 3.0]));
        assert!(matches!(
            s.push("q", &[1.0]),
            Err(SimError::DimensionMismatch {
                what: "q",
                expected: 2,
                got: 1
            })
        ));
        let mut e = Series::default();
        assert!(e.push("tau", &[]).is_ok());
        assert_eq!(e.len(), 1);
        assert_eq!(e.row(0), Some(&[][..]));
    }
}
