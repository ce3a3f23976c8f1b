from heli_cli.cli.app import main

main()
