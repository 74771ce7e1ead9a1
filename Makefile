# Two commands on a fresh machine: `make run` and `make test`. Everything else is optional.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
PORT ?= 8000
# the run `make export` ships: the fine-tune by default, RUN=runs/graspseg_dgcnn after `make train`
RUN ?= runs/graspseg_dgcnn_finetune
# the version the exported card records: set it for a new release (make export VERSION=1.4.0)
VERSION ?= 1.12.0
# the post-processing the card serves after the network, chosen on validation by bench/postprocess.py
# (docs/model.md): a checkpoint's export records none unless told; tests/test_release.py holds
# these to the shipped card
SHIFT ?= bottle=0.5,eyeglasses=0.5,headphones=0.25,knife=-0.25,mug=1.25,scissors=0.25
END_SEGMENT ?= knife
# the end-segment classes whose end is checked against the blunter end, whose edge is moved to
# where the object narrows, and whose part is cut back before a guard (bench/end_rules.py); their
# settings are model.geometry.end_check's, model.geometry.width_step's and model.geometry.guard_step's
END_CHECK ?= knife
WIDTH_STEP ?= knife
GUARD_STEP ?= knife
# the classes whose graspable edge is moved to where the radius steps out (bench/cap_step.py); the
# window and band are model.geometry.cap_step's
CAP_STEP ?= bottle
# per-class weights of the up-axis choice for orientation=any (bench/pose.py, docs/pose.md); the
# rest take the card's one weight
POSE_WEIGHTS ?= eyeglasses=10,headphones=1000,knife=0
# the classes whose up axis, for orientation=any, is their body's axis of revolution (bench/pose.py)
BODY_AXIS ?= mug
# the classes laid flat when sent z-up standing on an edge (bench/lie_flat.py); the tilt and ratio
# are model.geometry.pose's
LIE_FLAT ?= knife
# how far past the training range of graspable shares an up candidate still counts as inside
SHARE_SLACK ?= 0.2
# per class, the fills of an upload smaller than the network's count averaged (bench/fills.py)
FILLS ?= bottle=3,eyeglasses=4,mug=4,scissors=2
# the surface graph the card serves for mesh neighbourhoods (model.geometry.neighbourhood.GRAPHS)
GRAPH ?= tangent

.PHONY: install run test test-quick lint image vendor screenshot smoke dataset preview train finetune export evaluate protocols baselines export-baselines report bench openapi examples neighbourhoods clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[dev,train,report]'
	touch $(STAMP)

install: $(STAMP)

run: install  ## serve the shipped weights on http://127.0.0.1:$(PORT)
	GRASPSEG_PORT=$(PORT) $(BIN)/python -m app

test: install  ## the whole test suite
	$(BIN)/python -m pytest

test-quick: install  ## the suite without the slow tests (real servers, soak)
	$(BIN)/python -m pytest -m "not slow"

lint: install
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/hadolint Dockerfile

image:  ## build the service image and check that it runs, non-root, ready, answering (scripts/image.sh)
	scripts/image.sh

vendor:  ## three.js from the npm registry into app/static/vendor/three (pinned, integrity-checked)
	scripts/vendor_three.sh

screenshot: install  ## docs/viewer.png: the viewer page with the example mug, in headless chromium
	$(BIN)/python scripts/screenshot.py

smoke: install  ## start a real server and exercise it with curl
	bash scripts/smoke.sh

dataset: install  ## the synthetic data set under data/ (about 30 s)
	$(BIN)/graspseg-dataset --out data

preview: install  ## docs/preview.png: every sub-type of every class, coloured by label
	$(BIN)/graspseg-preview --out docs/preview.png

train: dataset  ## the shipped recipe from scratch, one config (resumable: ARGS=--resume)
	$(BIN)/graspseg-train configs/graspseg_dgcnn.toml $(ARGS)

finetune: dataset  ## the shipped weights fine-tuned by the shipped fine-tune recipe (resumable: ARGS=--resume)
	$(BIN)/graspseg-train configs/graspseg_dgcnn_finetune.toml $(ARGS)

export: dataset  ## $(RUN)'s best epoch to weights/graspseg_dgcnn.pt and its card, then its test metrics
	$(BIN)/graspseg-export $(RUN)/best.pt --out weights/graspseg_dgcnn.pt --version $(VERSION) --graph $(GRAPH) \
		--logit-shift $(SHIFT) --end-segment $(END_SEGMENT) --end-check $(END_CHECK) \
		--width-step $(WIDTH_STEP) --guard-step $(GUARD_STEP) --cap-step $(CAP_STEP) --pose-weights $(POSE_WEIGHTS) \
		--body-axis $(BODY_AXIS) --lie-flat $(LIE_FLAT) --share-slack $(SHARE_SLACK) --fills $(FILLS)
	$(BIN)/graspseg-evaluate --weights weights/graspseg_dgcnn.pt --data data --protocols all --write-card

evaluate: install  ## the served weights on the test sets (cached by sha256)
	$(BIN)/graspseg-evaluate --weights weights/graspseg_dgcnn.pt --data data

protocols: dataset  ## the served weights on clouds as clients send them, synthetic and ../shared/realdata (about 40 min)
	$(BIN)/graspseg-evaluate --weights weights/graspseg_dgcnn.pt --data data --sets --protocols all

BASELINES := pointnet pointnet2 dgcnn_knn_unweighted dgcnn_knn_weighted dgcnn_mesh_unweighted dgcnn_mesh_weighted

baselines: dataset  ## train the report's other methods, one after the other (resumable: ARGS=--resume)
	for b in $(BASELINES); do $(BIN)/graspseg-train configs/baseline_$$b.toml $(ARGS) || exit 1; done

export-baselines: dataset  ## export them to weights/baselines/ with their test-split metrics; networks alone, no smoothing
	for b in $(BASELINES); do \
	  $(BIN)/graspseg-export runs/baseline_$$b/best.pt --out weights/baselines/$$b.pt --name graspseg-$$b --smoothing none && \
	  $(BIN)/graspseg-evaluate --weights weights/baselines/$$b.pt --data data --sets test --write-card || exit 1; done

report: dataset  ## reports/benchmark.md and its figures, from the committed weights
	$(BIN)/graspseg-report --config configs/report_benchmark.toml --data data --out reports

bench: install  ## reports/performance.md (needs `hey`: apt-get install hey; a quiet machine, a few minutes)
	$(BIN)/python bench/performance.py --out reports/performance.md

openapi: install
	$(BIN)/graspseg-openapi

examples: install
	$(BIN)/graspseg-examples --out examples

neighbourhoods: dataset  ## the neighbourhood comparison in docs/neighbourhoods.md (about 30 min)
	$(BIN)/python bench/neighbourhoods.py --served --out docs/neighbourhoods.md

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
