//! Writes frames of a `replay.gif` as PNG files, to look at them one by one:
//! `cargo run -p mergeplan-replay --example gif_frame -- runs/one/replay.gif 0 20 40` writes
//! `runs/one/replay-frame-0.png`, `-20.png`, `-40.png` (the decoded GIF frames, palette and
//! all, not a fresh drawing).

use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let gif_path = args.next().ok_or("usage: gif_frame FILE.gif FRAME...")?;
    let wanted: Vec<usize> = args.map(|a| a.parse()).collect::<Result<_, _>>()?;
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut dec = opts.read_info(std::fs::File::open(&gif_path)?)?;
    let (w, h) = (dec.width() as u32, dec.height() as u32);
    let mut k = 0;
    while let Some(frame) = dec.read_next_frame()? {
        if wanted.contains(&k) {
            let rgb: Vec<u8> = frame
                .buffer
                .chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect();
            let out = Path::new(&gif_path).with_file_name(format!("replay-frame-{k}.png"));
            mergeplan_replay::render::write_png(&out, w, h, &rgb)?;
            println!("wrote {} (delay {} cs)", out.display(), frame.delay);
        }
        k += 1;
    }
    println!("{k} frames of {w} x {h}");
    Ok(())
}
