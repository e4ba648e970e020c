# The exported tdsmc controller against the exported FARA AT2 closed-form plant, in C.
#   make            export (tdsmc export-c --plant) and build ./tdsmc_example
#   make run        the scenario's run (the paper's 20 s at 1 kHz); prints the RMSE
#   make rt         60 s on the wall clock at 1 kHz (clock_nanosleep, absolute deadlines)
#   make clean
# Variables: SCENARIO (default paper; a name or a .toml path), TDSMC (the tdsmc command),
# CC, CFLAGS.
TDSMC ?= tdsmc
SCENARIO ?= paper
CC ?= cc
CFLAGS ?= -std=c99 -O2 -ffp-contract=off -Wall -Wextra -pedantic
GEN := gen

all: tdsmc_example

$(GEN)/stamp:
	$(TDSMC) export-c --scenario $(SCENARIO) --plant --out $(GEN)
	touch $@

tdsmc_example: main.c $(GEN)/stamp
	$(CC) $(CFLAGS) -I$(GEN) main.c $(GEN)/tdsmc_ctrl.c $(GEN)/tdsmc_plant.c -o $@ -lm

run: tdsmc_example
	./tdsmc_example

rt: tdsmc_example
	./tdsmc_example --rt 60

clean:
	rm -rf $(GEN) tdsmc_example

.PHONY: all run rt clean
