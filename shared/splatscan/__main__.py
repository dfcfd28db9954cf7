from splatscan.cli import main

main()
