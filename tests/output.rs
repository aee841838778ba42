//! The image files read back: EXR channels hold exactly the rendered
//! buffers, PNG and PPM hold the documented tone map.

use sphere::provenance::Provenance;
use sphere::{RenderOptions, Scene, output, render};

const SCENE: &str = r#"{
  "camera": {"fov": 40, "position": [0, 0, 0]},
  "pointlight": {"position": [0, 10, 0], "emission": [50, 50, 50]},
  "objects": [
    {"kind": "sphere", "position": [0, 0, 6], "color": [0.8, 0.2, 0.2], "params": {"radius": 1}},
    {"kind": "torus", "position": [1.5, 0, 7], "rotation": [60, 0, 0], "color": [0.2, 0.8, 0.2], "params": {"r1": 1, "r2": 0.3}}
  ],
  "render": {"width": 24, "height": 12, "spp": 2}
}"#;

#[test]
fn exr_png_and_ppm_hold_the_render() {
    let scene = Scene::from_json(SCENE, "t.json").unwrap();
    let image = render(&scene, &scene.settings, &RenderOptions::default(), &|_| {}).unwrap().image;
    let dir = tempfile::tempdir().unwrap();

    let exr_path = dir.path().join("t.exr");
    let options = RenderOptions::default();
    let made = Provenance::of_render(
        &scene.settings,
        &options,
        "t.json",
        Some(sphere::provenance::sha256_hex(SCENE.as_bytes())),
    );
    output::write_image(&exr_path, &image, 1.0, &made).unwrap();
    let file = exr::prelude::read_first_flat_layer_from_file(&exr_path).unwrap();
    let layer = &file.layer_data;
    // How it was made, as text attributes `sphere:KEY`, every one of them.
    let header: Vec<(String, String)> = layer
        .attributes
        .other
        .iter()
        .filter_map(|(k, v)| match v {
            exr::prelude::AttributeValue::Text(t) => Some((k.to_string(), t.to_string())),
            _ => None,
        })
        .collect();
    for (key, value) in &made.attributes {
        let found = header.iter().find(|(k, _)| *k == format!("sphere:{key}")).map(|(_, v)| v);
        assert_eq!(found, Some(value), "sphere:{key}");
    }
    assert_eq!(made.get("scene_sha256"), Some(sphere::provenance::sha256_hex(SCENE.as_bytes()).as_str()));
    assert_eq!((layer.size.0, layer.size.1), (24, 12));
    let channel = |name: &str| -> Vec<f32> {
        let c =
            layer.channel_data.list.iter().find(|c| c.name.to_string() == name).unwrap_or_else(|| panic!("no {name}"));
        match &c.sample_data {
            exr::prelude::FlatSamples::F32(v) => v.clone(),
            other => panic!("{name} is not f32: {other:?}"),
        }
    };
    let names: Vec<String> = layer.channel_data.list.iter().map(|c| c.name.to_string()).collect();
    for n in ["R", "G", "B"].iter().chain(output::EXR_AOV_CHANNELS.iter()) {
        assert!(names.contains(&n.to_string()), "{n} missing from {names:?}");
    }
    let (r, depth, id, ny, steps) =
        (channel("R"), channel("depth"), channel("object_id"), channel("normal.Y"), channel("steps"));
    for (i, p) in image.pixels.iter().enumerate() {
        assert_eq!(r[i], p.rgb[0]);
        assert_eq!(depth[i], p.depth);
        assert_eq!(id[i], p.object_id);
        assert_eq!(ny[i], p.normal[1]);
        assert_eq!(steps[i], p.steps);
    }
    assert!(id.contains(&0.0) && id.contains(&1.0) && id.contains(&-1.0));
    assert!(depth.contains(&f32::INFINITY));
    assert!(steps.iter().all(|&s| s >= 5.0), "every pixel marches at least a few steps");

    let png_path = dir.path().join("t.png");
    output::write_image(&png_path, &image, 1.5, &Provenance::default()).unwrap();
    let png = image::open(&png_path).unwrap().to_rgb8();
    assert_eq!(png.as_raw(), &sphere::output::srgb8(&image, 1.5));

    let ppm_path = dir.path().join("t.ppm");
    output::write_image(&ppm_path, &image, 1.5, &Provenance::default()).unwrap();
    let ppm = std::fs::read(&ppm_path).unwrap();
    let header = b"P6\n24 12\n255\n";
    assert_eq!(&ppm[..header.len()], header);
    assert_eq!(&ppm[header.len()..], png.as_raw().as_slice());

    // No temporary files are left beside the outputs.
    let mut names: Vec<String> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, ["t.exr", "t.png", "t.ppm"]);
}

/// The rows a PNG or PPM render streams to its file are the tone map of
/// the whole film, in order, whatever the engine and the threads; also
/// with a window of no bytes, where threads may run only a few bands ahead
/// of the writer (`bands::window`) and bands finish out of order and wait.
#[test]
fn streamed_outputs_are_the_tone_map_of_the_whole_film() {
    let mut scene = Scene::from_json(SCENE, "t.json").unwrap();
    scene.settings.width = 37;
    scene.settings.height = 150;
    scene.settings.exposure = 1.5;
    let dir = tempfile::tempdir().unwrap();
    for engine in ["baseline", "simd"] {
        for threads in [1, 2, 3] {
            let options = RenderOptions { engine: engine.into(), threads: Some(threads), ..RenderOptions::default() };
            let whole = render(&scene, &scene.settings, &options, &|_| {}).unwrap();
            let expected = output::srgb8(&whole.image, 1.5);
            let png_path = dir.path().join("s.png");
            let stats =
                output::render_to_file(&png_path, &scene, &scene.settings, &options, &Provenance::default(), &|_| {})
                    .unwrap();
            assert_eq!(stats.counters, whole.stats.counters, "{engine}, {threads} threads: the same work");
            let png = image::open(&png_path).unwrap().to_rgb8();
            assert_eq!(png.dimensions(), (37, 150));
            assert!(png.as_raw() == &expected, "{engine}, {threads} threads: the PNG is not the film's tone map");
            let ppm_path = dir.path().join("s.ppm");
            output::render_to_file(&ppm_path, &scene, &scene.settings, &options, &Provenance::default(), &|_| {})
                .unwrap();
            let ppm = std::fs::read(&ppm_path).unwrap();
            let header = b"P6\n37 150\n255\n";
            assert_eq!(&ppm[..header.len()], header);
            assert!(ppm[header.len()..] == expected, "{engine}, {threads} threads: the PPM is not the film's tone map");

            let mut rows = Vec::new();
            let mut collect = |b: &[u8]| -> sphere::Result<()> {
                rows.extend_from_slice(b);
                Ok(())
            };
            let mut film = sphere::film::Film::Rows(sphere::film::RowSink {
                window_bytes: 0,
                ..sphere::film::RowSink::new(1.5, &mut collect)
            });
            let never = std::sync::atomic::AtomicBool::new(false);
            sphere::engine::render_into(&scene, &scene.settings, &options, &|_| {}, &never, &mut film).unwrap();
            drop(film);
            assert!(rows == expected, "{engine}, {threads} threads, no window: the rows are not the film's tone map");
        }
    }
}

/// A row sink that fails stops the render with its error (the threads
/// neither hang waiting for the writer nor go on rendering), and a
/// cancelled streamed render ends as cancelled. With no window, threads
/// run at most a few bands ahead of the writer, so "went on to the end"
/// does not depend on how fast the threads are.
#[test]
fn a_failing_row_sink_or_a_cancel_stops_a_streamed_render() {
    use sphere::film::{Film, RowSink};
    use std::sync::atomic::{AtomicBool, Ordering};
    let mut scene = Scene::from_json(SCENE, "t.json").unwrap();
    scene.settings.width = 16;
    scene.settings.height = 400;
    for threads in [1, 2] {
        let options = RenderOptions { threads: Some(threads), ..RenderOptions::default() };
        let mut calls = 0;
        let mut write = |_: &[u8]| -> sphere::Result<()> {
            calls += 1;
            if calls == 5 {
                Err(sphere::Error::Io { file: "sink".into(), message: "disk full".into() })
            } else {
                Ok(())
            }
        };
        let rows = std::sync::atomic::AtomicU32::new(0);
        let progress = |r: u32| {
            rows.fetch_max(r, Ordering::Relaxed);
        };
        let mut film = Film::Rows(RowSink { window_bytes: 0, ..RowSink::new(1.0, &mut write) });
        let never = AtomicBool::new(false);
        let result = sphere::engine::render_into(&scene, &scene.settings, &options, &progress, &never, &mut film);
        match result {
            Err(sphere::Error::Io { message, .. }) => assert_eq!(message, "disk full"),
            other => panic!("{threads} threads: expected the sink's error, got {:?}", other.map(|_| ())),
        }
        drop(film);
        assert_eq!(calls, 5, "nothing is written after the failure");
        let rendered = rows.load(Ordering::Relaxed);
        assert!(rendered < 400, "{threads} threads: the render went on to the end ({rendered} rows)");

        let cancel = AtomicBool::new(false);
        let progress = |r: u32| {
            if r >= 20 {
                cancel.store(true, Ordering::Relaxed);
            }
        };
        let mut written = 0;
        let mut count = |b: &[u8]| -> sphere::Result<()> {
            written += b.len();
            Ok(())
        };
        let mut film = Film::Rows(RowSink { window_bytes: 0, ..RowSink::new(1.0, &mut count) });
        let result = sphere::engine::render_into(&scene, &scene.settings, &options, &progress, &cancel, &mut film);
        assert!(matches!(result, Err(sphere::Error::Cancelled)), "{threads} threads: not cancelled");
        drop(film);
        assert!(written < 16 * 400 * 3, "{threads} threads: every row was written after the cancel");
    }
}

/// A PNG carries how it was made as `sphere:KEY` text chunks, as an EXR
/// does as attributes.
#[test]
fn png_text_says_how_it_was_made() {
    let scene = Scene::from_json(SCENE, "t.json").unwrap();
    let options = RenderOptions { engine: "baseline".into(), ..RenderOptions::default() };
    let made = Provenance::of_render(
        &scene.settings,
        &options,
        "t.json",
        Some(sphere::provenance::sha256_hex(SCENE.as_bytes())),
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.png");
    output::render_to_file(&path, &scene, &scene.settings, &options, &made, &|_| {}).unwrap();
    let reader = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap())).read_info().unwrap();
    let text: Vec<(String, String)> =
        reader.info().uncompressed_latin1_text.iter().map(|t| (t.keyword.clone(), t.text.clone())).collect();
    assert_eq!(text.len(), made.attributes.len());
    for (key, value) in &made.attributes {
        assert!(text.contains(&(format!("sphere:{key}"), value.clone())), "sphere:{key} = {value}");
    }
    assert!(text.contains(&("sphere:engine".into(), "baseline".into())));
    assert!(text.contains(&("sphere:spp".into(), "2".into())));
}
