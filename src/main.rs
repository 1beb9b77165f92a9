//! The `alfd` command: `alfd run CONFIG`, `alfd validate CONFIG`,
//! `alfd plugins`, `alfd report DIR`.

use std::process::ExitCode;

fn main() -> ExitCode {
    match alfd::builtin_registry() {
        Ok(registry) => alfd::cli::main_with(registry),
        Err(e) => {
            eprintln!("error: built-in registry: {e}");
            ExitCode::from(1)
        }
    }
}
