//! The per-train report as a wayside unit sends it to its host: a framed
//! binary telegram.
//!
//! ```text
//! frame   = "WILD" | length: u32 | payload: length bytes | crc: u32
//! payload = version: u8 (1)
//!           axles: u16 | cars: u16 | speed_m_s: f32 | acceleration_m_s2: f32
//!           levels: u8, each: length u8 + UTF-8 name
//!           wheels: u16, each:
//!             car: u16 | truck: u8 | axle: u8 | side: u8 (0 left, 1 right)
//!             speed_m_s | average_n | maximum_n | dynamic_n | dynamic_ratio
//!             | peak_accel_m_s2: f32 each | cribs: u8 | coverage: f32
//!             | alarms: u32 (bit i: level i)
//! ```
//!
//! Integers and floats are little-endian; an unknown value is a NaN. The
//! CRC is CRC-32/ISO-HDLC (the CRC of Ethernet and zip) of the payload.
//! [`decode`] checks the magic, the length and the CRC before it reads a
//! byte of the payload.

use crate::detect::Report;
use crate::input::Rail;

const MAGIC: &[u8; 4] = b"WILD";
const VERSION: u8 = 1;
const CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// A wheel as the telegram carries it.
#[derive(Clone, Debug, PartialEq)]
pub struct TelegramWheel {
    pub car: u16,
    pub truck: u8,
    pub axle: u8,
    pub side: Rail,
    pub speed_m_s: f32,
    pub average_n: f32,
    pub maximum_n: f32,
    pub dynamic_n: f32,
    pub dynamic_ratio: f32,
    pub peak_accel_m_s2: f32,
    pub cribs: u8,
    pub coverage: f32,
    pub alarms: Vec<String>,
}

/// The per-train report of a telegram.
#[derive(Clone, Debug, PartialEq)]
pub struct Telegram {
    pub axles: u16,
    pub cars: u16,
    pub speed_m_s: f32,
    pub acceleration_m_s2: f32,
    pub levels: Vec<String>,
    pub wheels: Vec<TelegramWheel>,
}

/// Why a frame is refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TelegramError {
    #[error("the frame is {0} bytes, shorter than its 12-byte header and trailer")]
    Short(usize),
    #[error("the frame does not start with \"WILD\"")]
    Magic,
    #[error("the frame declares a {declared}-byte payload but holds {held}")]
    Length { declared: usize, held: usize },
    #[error("CRC mismatch: the frame carries {carried:#010x}, its payload gives {computed:#010x}")]
    Crc { carried: u32, computed: u32 },
    #[error("payload version {0}, this reader knows 1")]
    Version(u8),
    #[error("the payload ends inside {0}")]
    Truncated(&'static str),
    #[error("the payload: {0}")]
    Malformed(String),
}

/// Whether a report fits the telegram's fields.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("the report does not fit a telegram: {0}")]
pub struct TooLarge(String);

impl Telegram {
    pub fn from_report(report: &Report) -> Result<Telegram, TooLarge> {
        let narrow = |what: &str, v: usize, max: usize| {
            if v > max {
                Err(TooLarge(format!("{what} {v} is above {max}")))
            } else {
                Ok(v)
            }
        };
        if report.levels.len() > 32 {
            return Err(TooLarge(format!(
                "{} alarm levels, at most 32",
                report.levels.len()
            )));
        }
        if let Some(l) = report.levels.iter().find(|l| l.len() > 255) {
            return Err(TooLarge(format!("level name \"{l}\" is longer than 255 bytes")));
        }
        let wheels = report
            .wheels
            .iter()
            .map(|w| {
                Ok(TelegramWheel {
                    car: narrow("car", w.car, u16::MAX as usize)? as u16,
                    truck: narrow("truck", w.truck, 255)? as u8,
                    axle: narrow("axle", w.axle, 255)? as u8,
                    side: w.side,
                    speed_m_s: w.speed_m_s as f32,
                    average_n: w.average_n as f32,
                    maximum_n: w.maximum_n as f32,
                    dynamic_n: w.dynamic_n as f32,
                    dynamic_ratio: w.dynamic_ratio as f32,
                    peak_accel_m_s2: w.peak_accel_m_s2 as f32,
                    cribs: narrow("crib count", w.cribs, 255)? as u8,
                    coverage: w.coverage as f32,
                    alarms: w.alarms.clone(),
                })
            })
            .collect::<Result<Vec<_>, TooLarge>>()?;
        Ok(Telegram {
            axles: narrow("axle count", report.train.axles, u16::MAX as usize)? as u16,
            cars: narrow("car count", report.train.cars, u16::MAX as usize)? as u16,
            speed_m_s: report.train.speed_m_s as f32,
            acceleration_m_s2: report.train.acceleration_m_s2 as f32,
            levels: report.levels.clone(),
            wheels: {
                narrow("wheel count", wheels.len(), u16::MAX as usize)?;
                wheels
            },
        })
    }

    /// The telegram framed: magic, length, payload, CRC.
    pub fn encode(&self) -> Vec<u8> {
        let mut p = vec![VERSION];
        p.extend_from_slice(&self.axles.to_le_bytes());
        p.extend_from_slice(&self.cars.to_le_bytes());
        p.extend_from_slice(&self.speed_m_s.to_le_bytes());
        p.extend_from_slice(&self.acceleration_m_s2.to_le_bytes());
        p.push(self.levels.len() as u8);
        for l in &self.levels {
            p.push(l.len() as u8);
            p.extend_from_slice(l.as_bytes());
        }
        p.extend_from_slice(&(self.wheels.len() as u16).to_le_bytes());
        for w in &self.wheels {
            p.extend_from_slice(&w.car.to_le_bytes());
            p.extend_from_slice(&[w.truck, w.axle, u8::from(w.side == Rail::Right)]);
            for v in [
                w.speed_m_s,
                w.average_n,
                w.maximum_n,
                w.dynamic_n,
                w.dynamic_ratio,
                w.peak_accel_m_s2,
            ] {
                p.extend_from_slice(&v.to_le_bytes());
            }
            p.push(w.cribs);
            p.extend_from_slice(&w.coverage.to_le_bytes());
            let bits = self
                .levels
                .iter()
                .enumerate()
                .filter(|(_, l)| w.alarms.contains(l))
                .fold(0u32, |b, (i, _)| b | 1 << i);
            p.extend_from_slice(&bits.to_le_bytes());
        }
        let mut frame = Vec::with_capacity(p.len() + 12);
        frame.extend_from_slice(MAGIC);
        frame.extend_from_slice(&(p.len() as u32).to_le_bytes());
        frame.extend_from_slice(&p);
        frame.extend_from_slice(&CRC.checksum(&p).to_le_bytes());
        frame
    }
}

/// A cursor over the payload.
struct Payload<'a>(&'a [u8]);

impl<'a> Payload<'a> {
    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], TelegramError> {
        if self.0.len() < n {
            return Err(TelegramError::Truncated(what));
        }
        let (head, rest) = self.0.split_at(n);
        self.0 = rest;
        Ok(head)
    }

    fn u8(&mut self, what: &'static str) -> Result<u8, TelegramError> {
        Ok(self.take(1, what)?[0])
    }

    fn u16(&mut self, what: &'static str) -> Result<u16, TelegramError> {
        Ok(u16::from_le_bytes(
            self.take(2, what)?.try_into().expect("two bytes"),
        ))
    }

    fn u32(&mut self, what: &'static str) -> Result<u32, TelegramError> {
        Ok(u32::from_le_bytes(
            self.take(4, what)?.try_into().expect("four bytes"),
        ))
    }

    fn f32(&mut self, what: &'static str) -> Result<f32, TelegramError> {
        Ok(f32::from_bits(self.u32(what)?))
    }
}

/// The telegram of a frame, once its magic, length and CRC check out.
pub fn decode(frame: &[u8]) -> Result<Telegram, TelegramError> {
    if frame.len() < 12 {
        return Err(TelegramError::Short(frame.len()));
    }
    if &frame[..4] != MAGIC {
        return Err(TelegramError::Magic);
    }
    let declared = u32::from_le_bytes(frame[4..8].try_into().expect("four bytes")) as usize;
    let held = frame.len() - 12;
    if declared != held {
        return Err(TelegramError::Length { declared, held });
    }
    let payload = &frame[8..8 + declared];
    let carried = u32::from_le_bytes(frame[8 + declared..].try_into().expect("four bytes"));
    let computed = CRC.checksum(payload);
    if carried != computed {
        return Err(TelegramError::Crc { carried, computed });
    }
    let mut p = Payload(payload);
    let version = p.u8("the version")?;
    if version != VERSION {
        return Err(TelegramError::Version(version));
    }
    let axles = p.u16("the train")?;
    let cars = p.u16("the train")?;
    let speed_m_s = p.f32("the train")?;
    let acceleration_m_s2 = p.f32("the train")?;
    let levels = (0..p.u8("the levels")?)
        .map(|_| {
            let n = p.u8("a level")? as usize;
            String::from_utf8(p.take(n, "a level")?.to_vec())
                .map_err(|_| TelegramError::Malformed("a level name is not UTF-8".into()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let count = p.u16("the wheels")?;
    let mut wheels = Vec::with_capacity(count as usize);
    for _ in 0..count {
        let car = p.u16("a wheel")?;
        let truck = p.u8("a wheel")?;
        let axle = p.u8("a wheel")?;
        let side = match p.u8("a wheel")? {
            0 => Rail::Left,
            1 => Rail::Right,
            s => return Err(TelegramError::Malformed(format!("side {s} is neither 0 nor 1"))),
        };
        let mut f = [0f32; 6];
        for v in &mut f {
            *v = p.f32("a wheel")?;
        }
        let cribs = p.u8("a wheel")?;
        let coverage = p.f32("a wheel")?;
        let bits = p.u32("a wheel")?;
        if bits >> levels.len() != 0 {
            return Err(TelegramError::Malformed(format!(
                "alarm bits {bits:#x} beyond the {} levels",
                levels.len()
            )));
        }
        wheels.push(TelegramWheel {
            car,
            truck,
            axle,
            side,
            speed_m_s: f[0],
            average_n: f[1],
            maximum_n: f[2],
            dynamic_n: f[3],
            dynamic_ratio: f[4],
            peak_accel_m_s2: f[5],
            cribs,
            coverage,
            alarms: (0..levels.len())
                .filter(|i| bits & 1 << i != 0)
                .map(|i| levels[i].clone())
                .collect(),
        });
    }
    if !p.0.is_empty() {
        return Err(TelegramError::Malformed(format!(
            "{} bytes after the last wheel",
            p.0.len()
        )));
    }
    Ok(Telegram {
        axles,
        cars,
        speed_m_s,
        acceleration_m_s2,
        levels,
        wheels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn telegram() -> Telegram {
        Telegram {
            axles: 4,
            cars: 1,
            speed_m_s: 24.58,
            acceleration_m_s2: -0.01,
            levels: vec!["replace-in-service".into(), "dynamic-ratio".into()],
            wheels: vec![TelegramWheel {
                car: 1,
                truck: 2,
                axle: 1,
                side: Rail::Right,
                speed_m_s: 24.6,
                average_n: 146.8e3,
                maximum_n: 410.0e3,
                dynamic_n: 263.2e3,
                dynamic_ratio: 2.79,
                peak_accel_m_s2: f32::NAN,
                cribs: 8,
                coverage: 0.74,
                alarms: vec!["replace-in-service".into()],
            }],
        }
    }

    #[test]
    fn a_frame_reads_back() {
        let t = telegram();
        let back = decode(&t.encode()).unwrap();
        assert!(back.wheels[0].peak_accel_m_s2.is_nan());
        let mut t2 = t.clone();
        t2.wheels[0].peak_accel_m_s2 = 0.0;
        let mut b2 = back.clone();
        b2.wheels[0].peak_accel_m_s2 = 0.0;
        assert_eq!(b2, t2);
    }

    #[test]
    fn every_corrupted_byte_is_caught() {
        let frame = telegram().encode();
        for i in 0..frame.len() {
            for bit in [0x01u8, 0x80] {
                let mut bad = frame.clone();
                bad[i] ^= bit;
                assert!(decode(&bad).is_err(), "byte {i} bit {bit:#x} went unnoticed");
            }
        }
        let mut bad = frame.clone();
        bad[20] ^= 0x10;
        assert!(matches!(decode(&bad), Err(TelegramError::Crc { .. })));
        assert_eq!(
            decode(&frame[..frame.len() - 1]),
            Err(TelegramError::Length {
                declared: frame.len() - 12,
                held: frame.len() - 13
            })
        );
        assert_eq!(decode(&frame[..5]), Err(TelegramError::Short(5)));
    }
}
