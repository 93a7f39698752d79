//! Calendar timestamps as the datasets write them, turned into seconds since the Unix epoch
//! (1970-01-01T00:00:00, UTC; the files give no time zone, and only differences matter).

/// Days from 1970-01-01 to the proleptic Gregorian date `year-month-day` (negative before):
/// the civil-from-days inverse of Howard Hinnant's algorithm, exact for every date.
#[must_use]
pub fn days_from_civil(year: i64, month: u32, day: u32) -> i64 {
    let y = if month <= 2 { year - 1 } else { year };
    let era = y.div_euclid(400);
    let year_of_era = y - era * 400;
    let m = i64::from(month);
    let day_of_year = (153 * (if m > 2 { m - 3 } else { m + 9 }) + 2) / 5 + i64::from(day) - 1;
    let day_of_era = year_of_era * 365 + year_of_era / 4 - year_of_era / 100 + day_of_year;
    era * 146_097 + day_of_era - 719_468
}

fn is_leap(year: i64) -> bool {
    (year % 4 == 0 && year % 100 != 0) || year % 400 == 0
}

fn days_in_month(year: i64, month: u32) -> u32 {
    match month {
        2 if is_leap(year) => 29,
        2 => 28,
        4 | 6 | 9 | 11 => 30,
        _ => 31,
    }
}

/// A date and time of day, checked.
fn seconds(parts: [&str; 6], fraction: Option<&str>) -> Result<f64, String> {
    let number = |s: &str, what: &str, digits: usize| -> Result<u32, String> {
        if s.len() != digits || !s.bytes().all(|b| b.is_ascii_digit()) {
            return Err(format!("the {what} `{s}` is not {digits} digits"));
        }
        s.parse::<u32>().map_err(|_| format!("the {what} `{s}` is not a number"))
    };
    let year = i64::from(number(parts[0], "year", 4)?);
    let month = number(parts[1], "month", 2)?;
    let day = number(parts[2], "day", 2)?;
    let hour = number(parts[3], "hour", 2)?;
    let minute = number(parts[4], "minute", 2)?;
    let second = number(parts[5], "second", 2)?;
    if !(1..=12).contains(&month) {
        return Err(format!("month {month} is not in 1..=12"));
    }
    if day == 0 || day > days_in_month(year, month) {
        return Err(format!("day {day} is not in month {month} of {year}"));
    }
    if hour > 23 || minute > 59 || second > 60 {
        return Err(format!("{hour:02}:{minute:02}:{second:02} is not a time of day"));
    }
    let fraction = match fraction {
        None => 0.0,
        Some(f) if (1..=9).contains(&f.len()) && f.bytes().all(|b| b.is_ascii_digit()) => {
            // At most 9 digits: exact as an integer, one rounding in the division.
            let n: u32 = f.parse().map_err(|_| format!("the fraction `{f}` is not a number"))?;
            f64::from(n) / 10f64.powi(i32::try_from(f.len()).unwrap_or(9))
        }
        Some(f) => return Err(format!("the fraction of a second `{f}` is not 1 to 9 digits")),
    };
    let whole = days_from_civil(year, month, day) * 86_400
        + i64::from(hour) * 3600
        + i64::from(minute) * 60
        + i64::from(second);
    // |whole| < 2^53 for any 4-digit year: exact as f64.
    Ok(whole as f64 + fraction)
}

/// An ISO 8601 date and time, `YYYY-MM-DDTHH:MM:SS` with an optional fraction of a second
/// (`.` and 1 to 9 digits) and an optional `Z`, as Devon Island's `image-times.txt` writes
/// it: seconds since the Unix epoch.
///
/// # Errors
/// A message saying what part is wrong.
pub fn parse_iso8601(text: &str) -> Result<f64, String> {
    let bad = || format!("`{}` is not YYYY-MM-DDTHH:MM:SS[.fff]", crate::toml_file::short(text));
    let body = text.strip_suffix('Z').unwrap_or(text);
    let (date, time) = body.split_once('T').ok_or_else(bad)?;
    let (time, fraction) = match time.split_once('.') {
        Some((t, f)) => (t, Some(f)),
        None => (time, None),
    };
    let d: Vec<&str> = date.split('-').collect();
    let t: Vec<&str> = time.split(':').collect();
    match (d.as_slice(), t.as_slice()) {
        ([y, mo, da], [h, mi, s]) => {
            seconds([y, mo, da, h, mi, s], fraction).map_err(|e| format!("{}: {e}", bad()))
        }
        _ => Err(bad()),
    }
}

/// Katwijk's timestamp, `YYYY_MM_DD_HH_MM_SS_mmm` (`mmm` the milliseconds; any 1 to 9 digits
/// are read as the fraction of the second): seconds since the Unix epoch.
///
/// # Errors
/// A message saying what part is wrong.
pub fn parse_katwijk(text: &str) -> Result<f64, String> {
    let bad = || format!("`{}` is not YYYY_MM_DD_HH_MM_SS_mmm", crate::toml_file::short(text));
    let p: Vec<&str> = text.split('_').collect();
    match p.as_slice() {
        [y, mo, d, h, mi, s, f] => {
            seconds([y, mo, d, h, mi, s], Some(f)).map_err(|e| format!("{}: {e}", bad()))
        }
        _ => Err(bad()),
    }
}

/// A count of nanoseconds since the epoch (MADMAX's file names) as seconds: the whole
/// seconds exactly, the nanoseconds with one rounding.
#[must_use]
pub fn seconds_from_nanoseconds(ns: u64) -> f64 {
    (ns / 1_000_000_000) as f64 + (ns % 1_000_000_000) as f64 * 1e-9
}
