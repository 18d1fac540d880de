//! `docs/crtp-variables.md` lists every log variable ([`LOG_TOC`]) and every stock parameter
//! ([`EXTRA_PARAMS`]) the drone answers, with type, unit and meaning; this test keeps its
//! two tables equal to the code's. `cargo test -p swarmdeck-firmware --test crtp_variables_doc
//! -- --ignored` prints both tables to paste after a change.

use swarmdeck_firmware::crtp::{EXTRA_PARAMS, LOG_TOC};
use swarmdeck_protocol::{LogType, ParamType};

const DOC: &str = "docs/crtp-variables.md";

fn log_c_type(t: LogType) -> &'static str {
    match t {
        LogType::U8 => "uint8_t",
        LogType::U16 => "uint16_t",
        LogType::U32 => "uint32_t",
        LogType::I8 => "int8_t",
        LogType::I16 => "int16_t",
        LogType::I32 => "int32_t",
        LogType::F32 => "float",
        LogType::Fp16 => "FP16",
    }
}

fn param_c_type(t: ParamType) -> &'static str {
    match t {
        ParamType::I8 => "int8_t",
        ParamType::I16 => "int16_t",
        ParamType::I32 => "int32_t",
        ParamType::I64 => "int64_t",
        ParamType::U8 => "uint8_t",
        ParamType::U16 => "uint16_t",
        ParamType::U32 => "uint32_t",
        ParamType::U64 => "uint64_t",
        ParamType::Fp16 => "FP16",
        ParamType::F32 => "float",
        ParamType::F64 => "double",
    }
}

fn log_table() -> String {
    let mut s = String::from("| name | type | unit | meaning |\n|---|---|---|---|\n");
    for d in LOG_TOC {
        s += &format!(
            "| `{}.{}` | {} | {} | {} |\n",
            d.group,
            d.name,
            log_c_type(d.ty),
            d.unit,
            d.doc
        );
    }
    s
}

fn param_table() -> String {
    let mut s = String::from("| name | type | access | meaning |\n|---|---|---|---|\n");
    for e in EXTRA_PARAMS {
        s += &format!(
            "| `{}.{}` | {} | {} | {} |\n",
            e.group,
            e.name,
            param_c_type(e.ty),
            if e.read_only {
                "read-only"
            } else {
                "read-write"
            },
            e.doc
        );
    }
    s
}

/// The text between `<!-- NAME:start -->` and `<!-- NAME:end -->`.
fn between<'a>(doc: &'a str, name: &str) -> &'a str {
    let start = format!("<!-- {name}:start -->\n");
    let end = format!("<!-- {name}:end -->");
    let a = doc
        .find(&start)
        .unwrap_or_else(|| panic!("{DOC} has no {start:?}"))
        + start.len();
    let b = doc[a..]
        .find(&end)
        .unwrap_or_else(|| panic!("{DOC} has no {end:?}"))
        + a;
    &doc[a..b]
}

fn doc() -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(DOC);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn the_doc_lists_every_log_variable_and_stock_parameter_as_the_code_has_them() {
    let doc = doc();
    assert_eq!(
        between(&doc, "log-variables"),
        log_table(),
        "{DOC}'s log table is stale: run this test with --ignored and paste its output"
    );
    assert_eq!(
        between(&doc, "stock-parameters"),
        param_table(),
        "{DOC}'s parameter table is stale: run this test with --ignored and paste its output"
    );
}

#[test]
#[ignore = "prints the tables of docs/crtp-variables.md"]
fn print_the_tables() {
    println!(
        "<!-- log-variables:start -->\n{}<!-- log-variables:end -->",
        log_table()
    );
    println!(
        "<!-- stock-parameters:start -->\n{}<!-- stock-parameters:end -->",
        param_table()
    );
}
