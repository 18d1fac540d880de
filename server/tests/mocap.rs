//! Motion-capture sources over loopback, with datagrams built here: a fake NatNet server that
//! answers `NAT_CONNECT` and `NAT_REQUEST_MODELDEF` and streams frames, Vicon packets, and
//! short replay files. Every socket binds port 0 (no fixed ports).

/// In a module named `mocap` so that `cargo test -p swarmdeck-server mocap` selects these tests.
mod mocap {
    use std::collections::HashMap;
    use std::net::SocketAddr;
    use std::path::PathBuf;
    use std::sync::Arc;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::time::{Duration, Instant};

    use swarmdeck_server::mocap::natnet::{
        self, NAT_CONNECT, NAT_FRAMEOFDATA, NAT_MODELDEF, NAT_REQUEST_MODELDEF, NAT_SERVERINFO,
        NatNetVersion,
    };
    use swarmdeck_server::mocap::vicon;
    use swarmdeck_server::mocap::{
        BodyMap, MappedFrame, MocapError, MocapHandle, MocapParseError, MocapUri, start,
    };
    use tokio::net::UdpSocket;
    use tokio::time::timeout;

    // ---------------------------------------------------------------------------------------------
    // Encoders (test side, from the documented layouts).

    fn message(id: u16, payload: &[u8]) -> Vec<u8> {
        let mut out = id.to_le_bytes().to_vec();
        out.extend_from_slice(&u16::try_from(payload.len()).unwrap().to_le_bytes());
        out.extend_from_slice(payload);
        out
    }

    fn i32s(out: &mut Vec<u8>, values: &[i32]) {
        for v in values {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }

    fn f32s(out: &mut Vec<u8>, values: &[f32]) {
        for v in values {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }

    fn cstr(out: &mut Vec<u8>, s: &str) {
        out.extend_from_slice(s.as_bytes());
        out.push(0);
    }

    #[derive(Clone, Copy)]
    struct Rb {
        id: i32,
        position_m: [f32; 3],
        quat_xyzw: [f32; 4],
        valid: bool,
    }

    /// A section of a frame: its count, then (≥ 4.1) its byte count, then its bytes.
    fn section(out: &mut Vec<u8>, v: NatNetVersion, count: i32, bytes: &[u8]) {
        i32s(out, &[count]);
        if v.has_byte_counts() {
            i32s(out, &[i32::try_from(bytes.len()).unwrap()]);
        }
        out.extend_from_slice(bytes);
    }

    /// A `NAT_FRAMEOFDATA`: two marker sets, three other markers, the rigid bodies, then bytes that
    /// a parser must not need (skeleton count and junk).
    fn encode_frame(v: NatNetVersion, frame_number: i32, bodies: &[Rb]) -> Vec<u8> {
        let mut p = Vec::new();
        i32s(&mut p, &[frame_number]);
        let mut sets = Vec::new();
        for (name, n) in [("cf3", 3), ("all", 2)] {
            cstr(&mut sets, name);
            i32s(&mut sets, &[n]);
            for i in 0..n {
                f32s(&mut sets, &[i as f32, 7.0, 8.0]);
            }
        }
        section(&mut p, v, 2, &sets);
        let mut others = Vec::new();
        f32s(&mut others, &[1.0; 9]);
        section(&mut p, v, 3, &others);
        let mut rbs = Vec::new();
        for rb in bodies {
            i32s(&mut rbs, &[rb.id]);
            f32s(&mut rbs, &rb.position_m);
            f32s(&mut rbs, &rb.quat_xyzw);
            f32s(&mut rbs, &[0.0002]);
            rbs.extend_from_slice(&i16::from(rb.valid).to_le_bytes());
        }
        section(&mut p, v, i32::try_from(bodies.len()).unwrap(), &rbs);
        i32s(&mut p, &[0]); // no skeletons
        p.extend_from_slice(&[0xFF; 20]);
        message(NAT_FRAMEOFDATA, &p)
    }

    fn rigid_body_description(v: NatNetVersion, name: &str, id: i32) -> Vec<u8> {
        let mut d = Vec::new();
        cstr(&mut d, name);
        i32s(&mut d, &[id, -1]);
        f32s(&mut d, &[0.0, 0.0, 0.01]);
        i32s(&mut d, &[2]);
        f32s(&mut d, &[0.01, 0.0, 0.0, -0.01, 0.0, 0.0]);
        i32s(&mut d, &[1, 2]);
        if v.major >= 4 {
            cstr(&mut d, "m1");
            cstr(&mut d, "m2");
        }
        d
    }

    /// A `NAT_MODELDEF`: (≥ 4.1: an asset first, skipped by size), a marker set, the rigid bodies,
    /// a skeleton with one bone, and a force plate (where a pre-4.1 parser has to stop).
    fn encode_modeldef(v: NatNetVersion, bodies: &[(&str, i32)]) -> Vec<u8> {
        let mut datasets: Vec<(i32, Vec<u8>)> = Vec::new();
        if v.has_byte_counts() {
            datasets.push((6, vec![0xAB; 33]));
        }
        let mut set = Vec::new();
        cstr(&mut set, "all");
        i32s(&mut set, &[2]);
        cstr(&mut set, "a");
        cstr(&mut set, "b");
        datasets.push((0, set));
        for &(name, id) in bodies {
            datasets.push((1, rigid_body_description(v, name, id)));
        }
        let mut skeleton = Vec::new();
        cstr(&mut skeleton, "skel");
        i32s(&mut skeleton, &[50, 1]);
        skeleton.extend(rigid_body_description(v, "bone7", 51));
        datasets.push((2, skeleton));
        datasets.push((3, vec![0x55; 40]));
        let mut p = Vec::new();
        i32s(&mut p, &[i32::try_from(datasets.len()).unwrap()]);
        for (kind, body) in datasets {
            i32s(&mut p, &[kind]);
            if v.has_byte_counts() {
                i32s(&mut p, &[i32::try_from(body.len()).unwrap()]);
            }
            p.extend(body);
        }
        message(NAT_MODELDEF, &p)
    }

    fn encode_server_info(v: NatNetVersion) -> Vec<u8> {
        let mut p = vec![0u8; 256];
        p[..6].copy_from_slice(b"Motive");
        p.extend_from_slice(&[3, 1, 0, 0]);
        p.extend_from_slice(&[v.major, v.minor, 0, 0]);
        p.extend_from_slice(&1_000_000u64.to_le_bytes());
        p.extend_from_slice(&1511u16.to_le_bytes());
        p.push(0);
        p.extend_from_slice(&[239, 255, 42, 99]);
        message(NAT_SERVERINFO, &p)
    }

    struct ViconObj<'a> {
        name: &'a str,
        translation_mm: [f64; 3],
        rotation_xyz_rad: [f64; 3],
    }

    fn encode_vicon(frame_number: u32, objects: &[ViconObj<'_>]) -> Vec<u8> {
        let mut p = frame_number.to_le_bytes().to_vec();
        p.push(u8::try_from(objects.len()).unwrap());
        for o in objects {
            p.push(0);
            p.extend_from_slice(&72u16.to_le_bytes());
            let mut name = [0u8; 24];
            name[..o.name.len()].copy_from_slice(o.name.as_bytes());
            p.extend_from_slice(&name);
            for v in o.translation_mm.iter().chain(&o.rotation_xyz_rad) {
                p.extend_from_slice(&v.to_le_bytes());
            }
        }
        p
    }

    // ---------------------------------------------------------------------------------------------
    // Helpers.

    const VERSIONS: [NatNetVersion; 5] = [
        NatNetVersion::V3_0,
        NatNetVersion::new(3, 1),
        NatNetVersion::V4_0,
        NatNetVersion::V4_1,
        NatNetVersion::new(4, 2),
    ];

    fn sample_bodies() -> [Rb; 3] {
        let h = std::f32::consts::FRAC_1_SQRT_2;
        [
            Rb {
                id: 1,
                position_m: [1.0, 2.0, 0.5],
                quat_xyzw: [0.0, 0.0, 0.0, 1.0],
                valid: true,
            },
            Rb {
                id: 2,
                position_m: [-0.25, 0.75, 1.5],
                quat_xyzw: [0.0, 0.0, h, h],
                valid: true,
            },
            Rb {
                id: 7,
                position_m: [0.0; 3],
                quat_xyzw: [0.0, 0.0, 0.0, 1.0],
                valid: false,
            },
        ]
    }

    const SAMPLE_NAMES: [(&str, i32); 3] = [("cf3", 1), ("crazyflie12", 2), ("wand", 7)];

    fn close(a: &[f32], b: &[f32], tol: f32) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
    }

    const WAIT: Duration = Duration::from_secs(3);

    /// Waits until the newest frame satisfies `done`.
    async fn wait_for(
        handle: &mut MocapHandle,
        done: impl Fn(&MappedFrame) -> bool,
    ) -> Arc<MappedFrame> {
        let deadline = Instant::now() + WAIT;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let frame = timeout(left, handle.next_frame())
                .await
                .expect("timed out waiting for a frame")
                .expect("source ended");
            if done(&frame) {
                return frame;
            }
        }
    }

    async fn wait_until(what: &str, mut done: impl FnMut() -> bool) {
        let deadline = Instant::now() + WAIT;
        while !done() {
            assert!(Instant::now() < deadline, "timed out waiting for {what}");
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    }

    fn temp_file(name: &str, text: &str) -> PathBuf {
        static N: AtomicUsize = AtomicUsize::new(0);
        let path = std::env::temp_dir().join(format!(
            "swarmdeck-mocap-{}-{}-{name}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::write(&path, text).unwrap();
        path
    }

    // ---------------------------------------------------------------------------------------------
    // Pure parsers.

    #[test]
    fn natnet_frame_decodes_rigid_bodies_in_every_version() {
        let bodies = sample_bodies();
        for v in VERSIONS {
            let frame = natnet::parse_frame(&encode_frame(v, 1234, &bodies), v)
                .unwrap_or_else(|e| panic!("NatNet {v}: {e}"));
            assert_eq!(frame.frame_number, 1234, "{v}");
            assert_eq!(frame.rigid_bodies.len(), 3, "{v}");
            for (got, want) in frame.rigid_bodies.iter().zip(&bodies) {
                assert_eq!(got.id, want.id, "{v}");
                assert_eq!(got.position_m, want.position_m, "{v}");
                assert_eq!(got.quat_xyzw, want.quat_xyzw, "{v}");
                assert_eq!(got.tracking_valid, want.valid, "{v}");
                assert!((got.mean_error_m - 0.0002).abs() < 1e-9, "{v}");
            }
        }
    }

    #[test]
    fn natnet_frame_parsed_as_the_wrong_layout_is_not_silently_right() {
        // A 4.1 frame read as 3.0 takes the byte counts for data: it must not give the same bodies.
        let bytes = encode_frame(NatNetVersion::V4_1, 5, &sample_bodies());
        if let Ok(frame) = natnet::parse_frame(&bytes, NatNetVersion::V3_0) {
            assert_ne!(frame.rigid_bodies.len(), 3);
        }
    }

    #[test]
    fn natnet_every_cut_before_the_last_rigid_body_is_an_error() {
        let bodies = sample_bodies();
        for v in VERSIONS {
            let full = encode_frame(v, 9, &bodies);
            let needed = full.len() - 4 - 20; // the skeleton count and junk are not read
            for cut in 0..full.len() {
                // The header's length as sent (inconsistent) and as fixed to the cut.
                let prefix = &full[..cut];
                let as_sent = natnet::parse_frame(prefix, v);
                assert!(as_sent.is_err(), "{v}: cut {cut} parsed");
                if cut >= 4 {
                    let mut fixed = prefix.to_vec();
                    fixed[2..4].copy_from_slice(&u16::try_from(cut - 4).unwrap().to_le_bytes());
                    let result = natnet::parse_frame(&fixed, v);
                    if cut < needed {
                        assert!(result.is_err(), "{v}: cut {cut} of {needed} parsed");
                    } else {
                        assert_eq!(
                            result.map(|f| f.rigid_bodies.len()),
                            Ok(3),
                            "{v}: cut {cut}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn natnet_modeldef_maps_ids_to_names_in_every_version() {
        for v in VERSIONS {
            let def = natnet::parse_modeldef(&encode_modeldef(v, &SAMPLE_NAMES), v)
                .unwrap_or_else(|e| panic!("NatNet {v}: {e}"));
            let names = def.names();
            assert_eq!(
                names.len(),
                3,
                "{v}: {names:?} (skeleton bones are not bodies)"
            );
            for (name, id) in SAMPLE_NAMES {
                assert_eq!(names.get(&id).map(String::as_str), Some(name), "{v}");
            }
            assert_eq!(def.rigid_bodies[0].offset_m, [0.0, 0.0, 0.01]);
            // Before 4.1 the force plate has no size: parsing stops there.
            assert_eq!(def.complete, v.has_byte_counts(), "{v}");
            for cut in 4..encode_modeldef(v, &SAMPLE_NAMES).len() - 50 {
                let mut bytes = encode_modeldef(v, &SAMPLE_NAMES);
                bytes.truncate(cut);
                bytes[2..4].copy_from_slice(&u16::try_from(cut - 4).unwrap().to_le_bytes());
                assert!(natnet::parse_modeldef(&bytes, v).is_err(), "{v}: cut {cut}");
            }
        }
    }

    #[test]
    fn natnet_server_info_gives_the_version() {
        let info =
            natnet::parse_server_info(&encode_server_info(NatNetVersion::new(4, 1))).unwrap();
        assert_eq!(info.app_name, "Motive");
        assert_eq!(info.natnet_version, NatNetVersion::V4_1);
        assert_eq!(info.data_port, Some(1511));
        assert_eq!(info.multicast_group, None);
        assert!(matches!(
            natnet::parse_server_info(&message(NAT_SERVERINFO, &[0; 100])),
            Err(MocapParseError::Truncated { .. })
        ));
    }

    /// The rotation matrix of `Rz(rz) Ry(ry) Rx(rx)`, built from the three axis matrices.
    fn matrix_xyz(rx: f64, ry: f64, rz: f64) -> [[f64; 3]; 3] {
        let (sx, cx) = rx.sin_cos();
        let (sy, cy) = ry.sin_cos();
        let (sz, cz) = rz.sin_cos();
        let x = [[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]];
        let y = [[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]];
        let z = [[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]];
        let mul = |a: [[f64; 3]; 3], b: [[f64; 3]; 3]| {
            let mut m = [[0.0; 3]; 3];
            for (i, row) in m.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
                }
            }
            m
        };
        mul(z, mul(y, x))
    }

    fn quat_matrix([x, y, z, w]: [f64; 4]) -> [[f64; 3]; 3] {
        [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - z * w),
                2.0 * (x * z + y * w),
            ],
            [
                2.0 * (x * y + z * w),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - x * w),
            ],
            [
                2.0 * (x * z - y * w),
                2.0 * (y * z + x * w),
                1.0 - 2.0 * (x * x + y * y),
            ],
        ]
    }

    #[test]
    fn vicon_packet_converts_mm_and_euler_xyz() {
        let (rx, ry, rz) = (0.4, -0.3, 2.5);
        let bytes = encode_vicon(
            77,
            &[
                ViconObj {
                    name: "cf1",
                    translation_mm: [1000.0, -2000.0, 500.0],
                    rotation_xyz_rad: [0.0, 0.0, std::f64::consts::FRAC_PI_2],
                },
                ViconObj {
                    name: "a_name_of_24_characters!",
                    translation_mm: [1.0, 2.0, 3.0],
                    rotation_xyz_rad: [rx, ry, rz],
                },
            ],
        );
        let packet = vicon::parse_packet(&bytes).unwrap();
        assert_eq!(packet.frame_number, 77);
        let cf1 = packet.objects[0].to_body();
        assert_eq!(cf1.name, "cf1");
        assert_eq!(cf1.position_m, [1.0, -2.0, 0.5]);
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert!(close(&cf1.quat_xyzw.unwrap(), &[0.0, 0.0, h, h], 1e-6));
        assert!(cf1.tracked);

        let other = &packet.objects[1];
        assert_eq!(other.name, "a_name_of_24_characters!");
        assert!(close(
            &other.to_body().position_m,
            &[0.001, 0.002, 0.003],
            1e-9
        ));
        let q = vicon::euler_xyz_to_quat_xyzw(rx, ry, rz);
        let (a, b) = (quat_matrix(q), matrix_xyz(rx, ry, rz));
        for i in 0..3 {
            for j in 0..3 {
                assert!((a[i][j] - b[i][j]).abs() < 1e-12, "R[{i}][{j}]");
            }
        }
        for cut in 0..bytes.len() {
            assert!(vicon::parse_packet(&bytes[..cut]).is_err(), "cut {cut}");
        }
    }

    // ---------------------------------------------------------------------------------------------
    // NatNet over loopback.

    /// A fake NatNet server on 127.0.0.1: answers `NAT_CONNECT` with `NAT_SERVERINFO` and
    /// `NAT_REQUEST_MODELDEF` with `NAT_MODELDEF` in the layout of `v` (ignoring the first
    /// `ignore_modeldef` requests). `NAT_SERVERINFO` announces `announced`.
    struct FakeNatNet {
        command_addr: SocketAddr,
        connects: Arc<AtomicUsize>,
        modeldef_requests: Arc<AtomicUsize>,
        modeldefs_sent: Arc<AtomicUsize>,
        task: tokio::task::JoinHandle<()>,
    }

    impl FakeNatNet {
        async fn start(announced: NatNetVersion, v: NatNetVersion, ignore_modeldef: usize) -> Self {
            let socket = UdpSocket::bind("127.0.0.1:0").await.unwrap();
            let command_addr = socket.local_addr().unwrap();
            let connects = Arc::new(AtomicUsize::new(0));
            let modeldef_requests = Arc::new(AtomicUsize::new(0));
            let modeldefs_sent = Arc::new(AtomicUsize::new(0));
            let (c, m, s) = (
                Arc::clone(&connects),
                Arc::clone(&modeldef_requests),
                Arc::clone(&modeldefs_sent),
            );
            let task = tokio::spawn(async move {
                let mut buf = [0u8; 1500];
                loop {
                    let Ok((n, from)) = socket.recv_from(&mut buf).await else {
                        return;
                    };
                    match natnet::split_message(&buf[..n]) {
                        Ok((NAT_CONNECT, _)) => {
                            c.fetch_add(1, Ordering::SeqCst);
                            let _ = socket.send_to(&encode_server_info(announced), from).await;
                        }
                        Ok((NAT_REQUEST_MODELDEF, _))
                            if m.fetch_add(1, Ordering::SeqCst) >= ignore_modeldef =>
                        {
                            let _ = socket
                                .send_to(&encode_modeldef(v, &SAMPLE_NAMES), from)
                                .await;
                            s.fetch_add(1, Ordering::SeqCst);
                        }
                        _ => {}
                    }
                }
            });
            Self {
                command_addr,
                connects,
                modeldef_requests,
                modeldefs_sent,
                task,
            }
        }
    }

    impl Drop for FakeNatNet {
        fn drop(&mut self) {
            self.task.abort();
        }
    }

    fn natnet_uri(server: SocketAddr, extra: &str) -> MocapUri {
        format!(
            "natnet://127.0.0.1:{}?data_port=0&multicast=off&local=127.0.0.1{extra}",
            server.port()
        )
        .parse()
        .unwrap()
    }

    #[tokio::test]
    async fn natnet_loopback_maps_names_and_reports_rate_and_dropouts() {
        let v = NatNetVersion::V4_1;
        let server = FakeNatNet::start(v, v, 0).await;
        let mut handle = start(&natnet_uri(server.command_addr, ""), BodyMap::new())
            .await
            .unwrap();
        let data = handle.local_data_addr().unwrap();
        // The client asks for the version, then the names.
        wait_until("the model definition", || {
            server.modeldefs_sent.load(Ordering::SeqCst) >= 1
        })
        .await;
        assert!(server.connects.load(Ordering::SeqCst) >= 1);

        let sender = UdpSocket::bind("127.0.0.1:0").await.unwrap();
        let bodies = sample_bodies();
        let mut tick = tokio::time::interval(Duration::from_millis(10));
        for n in (1..=40).filter(|&n| n != 15) {
            tick.tick().await;
            sender
                .send_to(&encode_frame(v, n, &bodies), data)
                .await
                .unwrap();
            if n == 20 {
                sender
                    .send_to(b"\x07\x00\xff\xffgarbage", data)
                    .await
                    .unwrap();
            }
        }
        let frame = wait_for(&mut handle, |f| f.seq == 40).await;

        let cf3 = frame.drone(3).expect("cf3 → drone 3");
        assert_eq!(cf3.name, "cf3");
        assert_eq!(cf3.position_m, [1.0, 2.0, 0.5]);
        assert_eq!(cf3.quat_xyzw, Some([0.0, 0.0, 0.0, 1.0]));
        assert!(cf3.tracked);
        let cf12 = frame.drone(12).expect("crazyflie12 → drone 12");
        assert_eq!(cf12.position_m, [-0.25, 0.75, 1.5]);
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert!(close(&cf12.quat_xyzw.unwrap(), &[0.0, 0.0, h, h], 1e-6));
        assert_eq!(frame.drones.len(), 2);
        assert_eq!(frame.unmapped.len(), 1);
        assert_eq!(frame.unmapped[0].name, "wand");
        assert!(!frame.unmapped[0].tracked);

        let stats = handle.stats();
        assert_eq!(stats.frames, 39, "{stats:?}");
        assert_eq!(stats.frame_gaps, 1, "{stats:?}");
        assert_eq!(stats.missed_frames, 1, "{stats:?}");
        assert_eq!(stats.malformed, 1, "{stats:?}");
        assert_eq!(stats.unknown_bodies, 1, "{stats:?}");
        assert_eq!(handle.unknown_names(), ["wand"]);
        assert!(
            (50.0..200.0).contains(&stats.rate_hz),
            "rate {} Hz for 100 Hz",
            stats.rate_hz
        );
        assert!(stats.dropouts >= 1);
        assert_eq!(stats.last_error, None);

        // Silence: more than 3 frame intervals without frames is one more dropout.
        wait_until("a stall", || handle.stats().stalls >= 1).await;
        let stats = handle.stats();
        assert_eq!(stats.dropouts, stats.frame_gaps + stats.stalls);
        assert!(
            stats.last_frame_age_s.unwrap() >= 0.03,
            "a stall is 3 frame intervals of silence: {stats:?}"
        );
    }

    #[tokio::test]
    async fn natnet_3_with_forced_version_asks_again_for_names() {
        let v = NatNetVersion::V3_0;
        // The server ignores the first model-definition request.
        let server = FakeNatNet::start(NatNetVersion::new(2, 0), v, 1).await;
        let mut handle = start(
            &natnet_uri(server.command_addr, "&version=3.0"),
            BodyMap::with_explicit(HashMap::from([("wand".to_string(), 99)])),
        )
        .await
        .unwrap();
        let data = handle.local_data_addr().unwrap();
        let sender = UdpSocket::bind("127.0.0.1:0").await.unwrap();
        let bodies = sample_bodies();
        // Stream until names have arrived (the re-request comes after ~0.5 s).
        let streamer = tokio::spawn(async move {
            for n in 1..300 {
                let _ = sender.send_to(&encode_frame(v, n, &bodies), data).await;
                tokio::time::sleep(Duration::from_millis(10)).await;
            }
        });
        let early = wait_for(&mut handle, |_| true).await;
        assert!(early.drones.is_empty() || early.drone(3).is_some());
        let frame = wait_for(&mut handle, |f| f.drone(3).is_some()).await;
        streamer.abort();
        // The server's SERVERINFO says 2.0, but the URI forced 3.0.
        assert_eq!(frame.drone(99).map(|b| b.name.as_str()), Some("wand"));
        assert_eq!(
            frame.drone(12).map(|b| b.position_m),
            Some([-0.25, 0.75, 1.5])
        );
        assert!(server.modeldef_requests.load(Ordering::SeqCst) >= 2);
        assert_eq!(handle.stats().last_error, None);
    }

    #[tokio::test]
    async fn natnet_server_with_old_version_is_reported() {
        let server = FakeNatNet::start(NatNetVersion::new(2, 9), NatNetVersion::V4_1, 0).await;
        let handle = start(&natnet_uri(server.command_addr, ""), BodyMap::new())
            .await
            .unwrap();
        wait_until("the version error", || handle.stats().last_error.is_some()).await;
        let error = handle.stats().last_error.unwrap();
        assert!(error.contains("NatNet 2.9"), "{error}");
        assert_eq!(server.modeldef_requests.load(Ordering::SeqCst), 0);
    }

    // ---------------------------------------------------------------------------------------------
    // Vicon over loopback.

    #[tokio::test]
    async fn vicon_loopback_decodes_and_counts() {
        let uri: MocapUri = "vicon-udp://127.0.0.1:0".parse().unwrap();
        let mut handle = start(&uri, BodyMap::new()).await.unwrap();
        let addr = handle.local_data_addr().unwrap();
        let sender = UdpSocket::bind("127.0.0.1:0").await.unwrap();
        for n in (100..=110).filter(|&n| n != 105) {
            let objects = [
                ViconObj {
                    name: "cf1",
                    translation_mm: [1000.0, 2000.0, 500.0 + f64::from(n)],
                    rotation_xyz_rad: [0.0, 0.0, std::f64::consts::FRAC_PI_2],
                },
                ViconObj {
                    name: "table",
                    translation_mm: [0.0, 0.0, 700.0],
                    rotation_xyz_rad: [0.0; 3],
                },
            ];
            sender
                .send_to(&encode_vicon(n, &objects), addr)
                .await
                .unwrap();
            if n == 102 {
                sender.send_to(&[1, 2, 3], addr).await.unwrap();
            }
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
        let frame = wait_for(&mut handle, |f| f.seq == 110).await;
        let cf1 = frame.drone(1).unwrap();
        assert!(close(&cf1.position_m, &[1.0, 2.0, 0.61], 1e-6), "{cf1:?}");
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert!(close(&cf1.quat_xyzw.unwrap(), &[0.0, 0.0, h, h], 1e-6));
        assert_eq!(frame.unmapped[0].name, "table");
        let stats = handle.stats();
        assert_eq!(
            (
                stats.frames,
                stats.frame_gaps,
                stats.malformed,
                stats.unknown_bodies
            ),
            (10, 1, 1, 1),
            "{stats:?}"
        );
    }

    #[tokio::test]
    async fn random_datagrams_are_counted_and_the_source_keeps_running() {
        let uri: MocapUri = "vicon-udp://127.0.0.1:0".parse().unwrap();
        let mut handle = start(&uri, BodyMap::new()).await.unwrap();
        let addr = handle.local_data_addr().unwrap();
        let sender = UdpSocket::bind("127.0.0.1:0").await.unwrap();
        let mut state = 0x1234_5678_9ABC_DEF1u64;
        let sent = 200;
        for i in 0..sent {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let len = (state % 400) as usize + 1;
            let mut bytes: Vec<u8> = (0..len)
                .map(|k| (state.rotate_left(k as u32 % 64) >> 3) as u8)
                .collect();
            if i % 3 == 0 && len > 5 {
                bytes[4] = 1; // one item: parsing reaches the item header
            }
            sender.send_to(&bytes, addr).await.unwrap();
            if i % 20 == 0 {
                tokio::task::yield_now().await;
            }
        }
        let good = encode_vicon(
            1_000_000,
            &[ViconObj {
                name: "cf4",
                translation_mm: [1.0, 2.0, 3.0],
                rotation_xyz_rad: [0.0; 3],
            }],
        );
        sender.send_to(&good, addr).await.unwrap();
        let frame = wait_for(&mut handle, |f| f.drone(4).is_some()).await;
        assert_eq!(frame.seq, 1_000_000);
        let stats = handle.stats();
        assert_eq!(stats.frames + stats.malformed, sent + 1, "{stats:?}");
        assert!(stats.malformed > sent / 2, "{stats:?}");
    }

    #[tokio::test]
    async fn dropping_the_handle_stops_the_task_and_frees_the_port() {
        let uri: MocapUri = "vicon-udp://127.0.0.1:0".parse().unwrap();
        let handle = start(&uri, BodyMap::new()).await.unwrap();
        let addr = handle.local_data_addr().unwrap();
        drop(handle);
        wait_until("the port to be free", || {
            std::net::UdpSocket::bind(addr).is_ok()
        })
        .await;
    }

    // ---------------------------------------------------------------------------------------------
    // Replay.

    fn replay_line(t_s: f64, x: f32) -> String {
        format!(
            r#"{{"t_s": {t_s}, "bodies": [{{"name": "cf1", "position_m": [{x}, 0, 1], "quat_xyzw": [0, 0, 0, 1]}}, {{"name": "cf2", "position_m": [0, {x}, 1]}}]}}"#
        )
    }

    #[tokio::test]
    async fn replay_plays_lines_in_order_at_the_recorded_pace() {
        let text: String = (0..5)
            .map(|i| replay_line(10.0 + 0.05 * f64::from(i), i as f32) + "\n")
            .collect();
        let path = temp_file("pace.jsonl", &text);
        let uri: MocapUri = format!("replay:{}", path.display()).parse().unwrap();
        let mut handle = start(&uri, BodyMap::new()).await.unwrap();
        let mut frames = Vec::new();
        loop {
            match timeout(WAIT, handle.next_frame()).await.expect("stuck") {
                Ok(frame) => frames.push(frame),
                Err(MocapError::Ended) => break,
                Err(e) => panic!("{e}"),
            }
        }
        std::fs::remove_file(&path).ok();
        let xs: Vec<f32> = frames
            .iter()
            .map(|f| f.drone(1).unwrap().position_m[0])
            .collect();
        assert_eq!(xs, [0.0, 1.0, 2.0, 3.0, 4.0]);
        let seqs: Vec<u64> = frames.iter().map(|f| f.seq).collect();
        assert_eq!(seqs, [0, 1, 2, 3, 4]);
        assert_eq!(frames[2].drone(2).unwrap().quat_xyzw, None);
        let span_s = (frames[4].received_at - frames[0].received_at).as_secs_f64();
        assert!((0.195..0.35).contains(&span_s), "4 × 50 ms took {span_s} s");
        for pair in frames.windows(2) {
            let dt = (pair[1].received_at - pair[0].received_at).as_secs_f64();
            assert!(dt >= 0.045, "a frame came {dt} s after the previous one");
        }
        wait_until("the replay task to end", || handle.is_finished()).await;
        assert_eq!(handle.stats().frames, 5);
        assert_eq!(handle.stats().dropouts, 0);
    }

    #[tokio::test]
    async fn replay_loops_when_asked() {
        let text = [replay_line(0.0, 0.0), replay_line(0.02, 1.0)].join("\n");
        let path = temp_file("loop.jsonl", &text);
        let uri: MocapUri = format!("replay:{}?loop=1&speed=2", path.display())
            .parse()
            .unwrap();
        let mut handle = start(&uri, BodyMap::new()).await.unwrap();
        let frame = wait_for(&mut handle, |f| f.seq >= 6).await;
        std::fs::remove_file(&path).ok();
        // Passes are 0.04 s / 2 = 20 ms long; frame 6 is pass 3's first line.
        let x = frame.drone(1).unwrap().position_m[0];
        assert_eq!(x, if frame.seq % 2 == 0 { 0.0 } else { 1.0 });
        assert!(!handle.is_finished());
    }

    #[tokio::test]
    async fn replay_bad_line_names_the_file_and_line() {
        let text = format!(
            "{}\n\n{}\n{{\"t_s\": 0.2, \"bodies\": [{{}}]}}\n",
            replay_line(0.0, 0.0),
            replay_line(0.1, 0.0)
        );
        let path = temp_file("bad.jsonl", &text);
        let uri: MocapUri = format!("replay:{}", path.display()).parse().unwrap();
        let err = start(&uri, BodyMap::new()).await.unwrap_err();
        std::fs::remove_file(&path).ok();
        assert!(matches!(err, MocapError::Replay { line: 4, .. }), "{err}");
        let message = err.to_string();
        assert!(
            message.contains("line 4") && message.contains("bad.jsonl"),
            "{message}"
        );

        let uri: MocapUri = "replay:/nonexistent/swarmdeck/poses.jsonl".parse().unwrap();
        let err = start(&uri, BodyMap::new()).await.unwrap_err();
        assert!(matches!(err, MocapError::Io { .. }), "{err}");
    }

    #[tokio::test]
    async fn sim_parses_but_has_nothing_to_start() {
        let uri: MocapUri = "sim".parse().unwrap();
        assert_eq!(uri, MocapUri::Sim);
        assert!(matches!(
            start(&uri, BodyMap::new()).await,
            Err(MocapError::Sim)
        ));
        let err = "natnet://host?version=x".parse::<MocapUri>().unwrap_err();
        assert!(err.to_string().contains("natnet://host?version=x"), "{err}");
    }
}
