//! The writer: one record per line, numbers in Rust's shortest round-trip
//! form, so a written file reads back bit for bit and is byte-identical for
//! identical input.

use crate::{FORMAT_NAME, FORMAT_VERSION, Header, Record};
use std::fmt::Write as _;
use std::io::{self, Write};

/// Writes a scenario file.
pub struct ScenarioWriter<W: Write> {
    out: W,
    line: String,
}

fn num(s: &mut String, x: f64) {
    // `{:?}` is the shortest representation that reads back exactly and always
    // has a decimal point or exponent; non-finite values never reach here.
    let _ = write!(s, "{x:?}");
}

fn vec3(s: &mut String, v: &[f64; 3]) {
    s.push('[');
    num(s, v[0]);
    s.push(',');
    num(s, v[1]);
    s.push(',');
    num(s, v[2]);
    s.push(']');
}

fn json_string(s: &mut String, text: &str) {
    s.push_str(&serde_json::to_string(text).unwrap_or_else(|_| "\"\"".into()));
}

impl<W: Write> ScenarioWriter<W> {
    /// Starts a file by writing its header.
    pub fn new(out: W, header: &Header) -> io::Result<Self> {
        let mut w = Self {
            out,
            line: String::with_capacity(512),
        };
        let s = &mut w.line;
        let _ = write!(
            s,
            "{{\"type\":\"header\",\"format\":\"{FORMAT_NAME}\",\"version\":{FORMAT_VERSION},\"field\":"
        );
        if rt_config::FieldDimensions::preset(&header.field_name) == Some(header.field) {
            json_string(s, &header.field_name);
        } else {
            for (i, (k, v)) in header.field.named().into_iter().enumerate() {
                let _ = write!(s, "{}\"{k}\":", if i == 0 { '{' } else { ',' });
                num(s, v);
            }
            s.push('}');
        }
        if let Some(p) = header.initial_pose {
            s.push_str(",\"initial_pose\":{\"x\":");
            num(s, p.x);
            s.push_str(",\"y\":");
            num(s, p.y);
            s.push_str(",\"theta\":");
            num(s, p.theta);
            s.push('}');
        }
        if !header.description.is_empty() {
            s.push_str(",\"description\":");
            json_string(s, &header.description);
        }
        if !header.ignore_types.is_empty() {
            s.push_str(",\"ignore_types\":[");
            for (i, t) in header.ignore_types.iter().enumerate() {
                if i > 0 {
                    s.push(',');
                }
                json_string(s, t);
            }
            s.push(']');
        }
        s.push_str("}\n");
        w.flush_line()?;
        Ok(w)
    }

    fn flush_line(&mut self) -> io::Result<()> {
        self.out.write_all(self.line.as_bytes())?;
        self.line.clear();
        Ok(())
    }

    /// Writes one record. Non-finite numbers are refused (they are not JSON).
    pub fn write(&mut self, record: &Record) -> io::Result<()> {
        if !record_is_finite(record) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("record at t = {} holds a non-finite number", record.t()),
            ));
        }
        if let Record::Reset { t, request } = record
            && let Err(e) = crate::strict::check_reset(request)
        {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("reset at t = {t}: {e}"),
            ));
        }
        let s = &mut self.line;
        match record {
            Record::Imu { t, gyro, accel } => {
                s.push_str("{\"type\":\"imu\",\"t\":");
                num(s, *t);
                s.push_str(",\"gyro\":");
                vec3(s, gyro);
                s.push_str(",\"accel\":");
                vec3(s, accel);
            }
            Record::Kinematics { t, feet } => {
                s.push_str("{\"type\":\"kinematics\",\"t\":");
                num(s, *t);
                s.push_str(",\"feet\":[");
                for (i, f) in feet.iter().enumerate() {
                    if i > 0 {
                        s.push(',');
                    }
                    let _ = write!(s, "{{\"id\":{},\"contact\":{},\"pos\":", f.id, f.contact);
                    vec3(s, &f.pos);
                    if let Some(c) = &f.cov {
                        s.push_str(",\"cov\":");
                        vec3(s, c);
                    }
                    s.push('}');
                }
                s.push(']');
            }
            Record::Odometry { t, pose } | Record::Truth { t, pose } => {
                let ty = if matches!(record, Record::Odometry { .. }) {
                    "odometry"
                } else {
                    "truth"
                };
                let _ = write!(s, "{{\"type\":\"{ty}\",\"t\":");
                num(s, *t);
                s.push_str(",\"x\":");
                num(s, pose.x);
                s.push_str(",\"y\":");
                num(s, pose.y);
                s.push_str(",\"theta\":");
                num(s, pose.theta);
            }
            Record::Reset { t, request } => {
                s.push_str("{\"type\":\"reset\",\"t\":");
                num(s, *t);
                let kind = shared_types::reset_kind::name(request.kind).unwrap_or("?");
                let _ = write!(s, ",\"kind\":\"{kind}\"");
                if request.kind == shared_types::reset_kind::SET_POSE {
                    s.push_str(",\"poses\":[");
                    for (i, p) in request.poses().iter().enumerate() {
                        if i > 0 {
                            s.push(',');
                        }
                        vec3(s, &[p.x, p.y, p.theta]);
                    }
                    s.push_str("],\"spread\":");
                    vec3(s, &request.spread);
                }
            }
            Record::Landmarks { t, observations } => {
                s.push_str("{\"type\":\"landmarks\",\"t\":");
                num(s, *t);
                s.push_str(",\"observations\":[");
                for (i, o) in observations.iter().enumerate() {
                    if i > 0 {
                        s.push(',');
                    }
                    let _ = write!(s, "{{\"label\":\"{}\",\"x\":", o.label.name());
                    num(s, o.x);
                    s.push_str(",\"y\":");
                    num(s, o.y);
                    if let Some(c) = o.confidence {
                        s.push_str(",\"confidence\":");
                        num(s, c);
                    }
                    s.push('}');
                }
                s.push(']');
            }
        }
        s.push_str("}\n");
        self.flush_line()
    }

    /// Flushes and returns the inner writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

fn record_is_finite(r: &Record) -> bool {
    let f3 = |v: &[f64; 3]| v.iter().all(|x| x.is_finite());
    match r {
        Record::Imu { t, gyro, accel } => t.is_finite() && f3(gyro) && f3(accel),
        Record::Kinematics { t, feet } => {
            t.is_finite()
                && feet
                    .iter()
                    .all(|f| f3(&f.pos) && f.cov.as_ref().is_none_or(f3))
        }
        Record::Odometry { t, pose } | Record::Truth { t, pose } => {
            t.is_finite() && pose.is_finite()
        }
        Record::Reset { t, request } => {
            t.is_finite()
                && request.spread.iter().all(|x| x.is_finite())
                && request
                    .poses()
                    .iter()
                    .all(|p| p.x.is_finite() && p.y.is_finite() && p.theta.is_finite())
        }
        Record::Landmarks { t, observations } => {
            t.is_finite()
                && observations.iter().all(|o| {
                    o.x.is_finite() && o.y.is_finite() && o.confidence.is_none_or(f64::is_finite)
                })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{FootRecord, Observation, Scenario};
    use claploc_geometry::Pose;
    use shared_types::Label;

    #[test]
    fn write_then_read_is_exact() {
        let header = Header::for_preset(
            "kid-size",
            Some(Pose::new(-1.0, 0.5, 0.1)),
            "round \"trip\"",
        )
        .unwrap();
        let mut s = Scenario::new(header);
        s.push(Record::Imu {
            t: 0.002,
            gyro: [0.1, -0.2, 1.0 / 3.0],
            accel: [1e-300, 0.0, 9.81],
        });
        s.push(Record::Kinematics {
            t: 0.002,
            feet: vec![
                FootRecord {
                    id: 0,
                    contact: true,
                    pos: [0.02, 0.1, -0.85],
                    cov: Some([1e-4, 2e-4, 3e-4]),
                },
                FootRecord {
                    id: 1,
                    contact: false,
                    pos: [0.15, -0.1, -0.8],
                    cov: None,
                },
            ],
        });
        s.push(Record::Odometry {
            t: 0.01,
            pose: Pose::new(0.31, -0.02, 0.05),
        });
        s.push(Record::Landmarks {
            t: 0.025,
            observations: vec![
                Observation {
                    label: Label::L,
                    x: 2.1,
                    y: 0.8,
                    confidence: None,
                },
                Observation {
                    label: Label::G,
                    x: 3.4,
                    y: -1.2,
                    confidence: Some(0.9),
                },
            ],
        });
        s.push(Record::Landmarks {
            t: 0.05,
            observations: vec![],
        });
        s.push(Record::Truth {
            t: 0.06,
            pose: Pose::new(-2.99, -2.0, -3.0),
        });
        let mut buf = Vec::new();
        let mut w = ScenarioWriter::new(&mut buf, &s.header).unwrap();
        for r in s.records() {
            w.write(&r).unwrap();
        }
        w.finish().unwrap();
        let back = Scenario::from_reader(&buf[..], "mem").unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn custom_field_round_trips() {
        let mut d = rt_config::FieldDimensions::ADULT_SIZE;
        d.length = 12.0;
        let header = Header {
            field_name: "custom".into(),
            field: d,
            initial_pose: None,
            description: String::new(),
            ignore_types: vec!["ball".into()],
        };
        let mut buf = Vec::new();
        ScenarioWriter::new(&mut buf, &header)
            .unwrap()
            .finish()
            .unwrap();
        assert_eq!(
            String::from_utf8(buf.clone()).unwrap(),
            concat!(
                r#"{"type":"header","format":"claploc-scenario","version":1,"field":{"length":12.0,"#,
                r#""width":9.0,"goal_area_length":1.0,"goal_area_width":4.0,"penalty_area_length":3.0,"#,
                r#""penalty_area_width":6.0,"penalty_mark_distance":2.1,"centre_circle_diameter":3.0,"#,
                r#""goal_width":2.6,"border":1.0},"ignore_types":["ball"]}"#,
                "\n"
            )
        );
        let back = Scenario::from_reader(&buf[..], "mem").unwrap();
        assert_eq!(back.header.field, d);
        assert_eq!(back.header.ignore_types, vec!["ball".to_string()]);
    }

    #[test]
    fn non_finite_is_refused() {
        let header = Header::for_preset("spl", None, "").unwrap();
        let mut w = ScenarioWriter::new(Vec::new(), &header).unwrap();
        assert!(
            w.write(&Record::Truth {
                t: 0.0,
                pose: Pose {
                    x: f64::NAN,
                    y: 0.0,
                    theta: 0.0
                }
            })
            .is_err()
        );
    }

    /// Equal-time records of different kinds in an order that is not the
    /// kinds' (truth, landmarks, odometry before imu), as a file may have them.
    fn equal_times_out_of_kind_order() -> Scenario {
        let mut s = Scenario::new(Header::for_preset("spl", None, "").unwrap());
        let pose = |x| Pose::new(x, 0.0, 0.0);
        for k in 0..4000u32 {
            let t = f64::from(k / 4) * 0.01;
            match k % 8 {
                0 => s.push(Record::Truth { t, pose: pose(t) }),
                1 => s.push(Record::Landmarks {
                    t,
                    observations: vec![],
                }),
                2 => s.push(Record::Odometry { t, pose: pose(-t) }),
                3 | 4 => s.push(Record::Imu {
                    t,
                    gyro: [0.0, 0.0, t],
                    accel: [0.0, 0.0, 9.81],
                }),
                5 => s.push(Record::Kinematics { t, feet: vec![] }),
                6 => s.push(Record::Odometry { t, pose: pose(t) }),
                _ => s.push(Record::Truth {
                    t,
                    pose: pose(2.0 * t),
                }),
            }
        }
        s
    }

    #[test]
    fn equal_time_records_keep_their_order_through_load_and_save() {
        let s = equal_times_out_of_kind_order();
        let kinds: Vec<&str> = s
            .records()
            .iter()
            .take(8)
            .map(|r| match r {
                Record::Imu { .. } => "imu",
                Record::Kinematics { .. } => "kinematics",
                Record::Odometry { .. } => "odometry",
                Record::Landmarks { .. } => "landmarks",
                Record::Truth { .. } => "truth",
                Record::Reset { .. } => "reset",
            })
            .collect();
        // records built in code: in the order pushed
        assert_eq!(
            kinds,
            [
                "truth",
                "landmarks",
                "odometry",
                "imu",
                "imu",
                "kinematics",
                "odometry",
                "truth"
            ]
        );
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.jsonl"), dir.path().join("b.jsonl"));
        s.save(&a).unwrap();
        let loaded = Scenario::load(&a).unwrap();
        assert_eq!(loaded, s);
        loaded.save(&b).unwrap();
        let bytes = std::fs::read(&a).unwrap();
        assert_eq!(bytes, std::fs::read(&b).unwrap(), "load -> save reordered");
        // read in two parts, cut anywhere: the same order
        for cut in [bytes.len() as u64 / 3, bytes.len() as u64 / 2, 12_345] {
            let two = crate::load::load_in_two(&a, std::fs::File::open(&a).unwrap(), cut);
            assert_eq!(two.unwrap().records(), s.records(), "cut {cut}");
        }
    }

    #[test]
    fn vectors_edited_directly_merge_by_time_then_kind() {
        let mut s = equal_times_out_of_kind_order();
        s.truth.truncate(10);
        let r = s.records();
        assert!(matches!(r[0], Record::Imu { .. }), "{:?}", r[0]);
        assert!(r.windows(2).all(|w| w[0].t() <= w[1].t()));
        assert_eq!(
            r.len(),
            s.imu.len() + s.kinematics.len() + s.odometry.len() + s.landmarks.len() + 10
        );
        // and a scenario equals its own file
        let mut buf = Vec::new();
        let mut w = ScenarioWriter::new(&mut buf, &s.header).unwrap();
        for rec in &r {
            w.write(rec).unwrap();
        }
        w.finish().unwrap();
        assert_eq!(Scenario::from_reader(&buf[..], "mem").unwrap(), s);
    }
}
