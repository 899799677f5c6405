fn main() {
    // A large stack for the whole command line: a second line of defence behind the
    // nesting limits of the formula parser.
    std::process::exit(opq::parallel::on_big_stack(opq::cli::main));
}
