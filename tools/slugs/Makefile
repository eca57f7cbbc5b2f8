# Native slugs-compatible GR(1) solver on BuDDy.  `make -C tools/slugs` builds build/slugs.
CXX      ?= g++
CXXFLAGS ?= -O2 -g0
CXXFLAGS += -std=c++17 -Wall -Wextra -MMD -MP
LDLIBS   := -lbdd
SRC      := $(wildcard src/*.cpp)
OBJ      := $(patsubst src/%.cpp,build/obj/%.o,$(SRC))
BIN      := build/slugs

.PHONY: all clean
all: $(BIN)

$(BIN): $(OBJ)
	$(CXX) $(CXXFLAGS) -o $@ $(OBJ) $(LDLIBS)

build/obj/%.o: src/%.cpp | build/obj
	$(CXX) $(CXXFLAGS) -c -o $@ $<

build/obj:
	mkdir -p $@

clean:
	rm -rf build

-include $(OBJ:.o=.d)
