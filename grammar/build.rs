fn main() {
    // Generates the LR parser from src/grammar.lalrpop into OUT_DIR.
    lalrpop::process_src().expect("grammar/src/grammar.lalrpop failed to build");
}
