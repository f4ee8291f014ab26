from . import main

main(prog_name="dmpc-codegen")
