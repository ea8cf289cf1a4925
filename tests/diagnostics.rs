use vib::driver::{run_source, Options};
use vib::report::diagnostics::render_all;
use vib::report::diagnostics::Style;

#[test]
fn explore() {
    let mut names: Vec<_> = std::fs::read_dir(std::env::var("CASES").unwrap())
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    names.sort();
    for p in names {
        let src = std::fs::read_to_string(&p).unwrap();
        let stem = p.file_stem().unwrap().to_string_lossy().to_string();
        let out =
            std::panic::catch_unwind(|| run_source("model.vib", &src, None, &Options::default()));
        match out {
            Err(_) => println!("##### {stem}: PANIC"),
            Ok(out) => {
                let mut items: Vec<_> = out
                    .items
                    .iter()
                    .map(|i| (i.code.clone(), i.warning))
                    .collect();
                let _ = &mut items;
                println!(
                    "##### {stem}: stop={:?} code={} test={} items={:?}",
                    out.stop,
                    vib::cli::code(&out, false, false),
                    vib::cli::code(&out, false, true),
                    items
                );
                if !stem.starts_with("deep") {
                    print!("{}", render_all(&out, &Style::plain()));
                } else {
                    let r = render_all(&out, &Style::plain());
                    println!("{}", &r[..r.len().min(3000)]);
                }
            }
        }
    }
}
