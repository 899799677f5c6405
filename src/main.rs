fn main() {
    std::process::exit(opq::cli::main());
}
