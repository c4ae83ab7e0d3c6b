fn main() {
    std::process::exit(mirrorvis::cli::main());
}
