# Two commands on a fresh machine: `make run` and `make test`. Everything else is optional.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
PORT ?= 8000

.PHONY: install run test lint smoke dataset preview train train-stage12 train-stage11 train-stage10 train-stage8 train-stage7 train-stage6 train-stage5 train-stage4 train-stage3 train-stage2 train-stage1 train-base export evaluate baselines export-baselines report bench openapi examples neighbourhoods clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

run: install  ## serve the shipped weights on http://127.0.0.1:$(PORT)
	GRASPSEG_PORT=$(PORT) $(BIN)/python -m app

test: install  ## the whole test suite
	$(BIN)/python -m pytest

lint: install
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/hadolint Dockerfile

smoke: install  ## start a real server and exercise it with curl
	bash scripts/smoke.sh

dataset: install  ## the default synthetic data set under data/ (about 35 s)
	$(BIN)/graspseg-dataset --out data

preview: install
	$(BIN)/graspseg-preview --out docs/preview.png

train: dataset  ## the shipped model: the thirteenth fine-tune, the first on the outer-surface data, from weights/checkpoints/ (resumable: add ARGS=--resume)
	$(BIN)/graspseg-train configs/partseg_dgcnn_mesh_finetune_stage13.toml $(ARGS)

train-stage12: dataset  ## the twelfth fine-tune (on the data set before the parts were joined); the mean of its epochs 3-7 is weights/checkpoints/partseg_dgcnn_mesh_finetune_stage12.average_03-07.pt, which `make train` starts from
	$(BIN)/graspseg-train configs/partseg_dgcnn_mesh_finetune_stage12.toml $(ARGS)

train-stage11: dataset  ## the eleventh fine-tune; its best epoch (6) is weights/checkpoints/partseg_dgcnn_mesh_finetune_stage11.best.pt, which `make train-stage12` starts from
	$(BIN)/graspseg-train configs/partseg_dgcnn_mesh_finetune_stage11.toml $(ARGS)

train-stage10: dataset  ## the tenth fine-tune; `make train` starts from the mean of its epochs 7 and 8 (graspseg-average runs/partseg_dgcnn_mesh_finetune_stage10/epochs/epoch_0{7,8}.pt --out weights/checkpoints/partseg_dgcnn_mesh_finetune_stage10.average_07-08.pt)
	$(BIN)/graspseg-train configs/partseg_dgcnn_mesh_finetune_stage10.toml $(ARGS)

train-stage8: dataset  ## the eighth fine-tune, which `make train-stage10` starts from (save its best.pt's model to weights/checkpoints/ to use it)
	$(BIN)/graspseg-train configs/partseg_dgcnn_mesh_finetune_stage8.toml $(ARGS)

train-stage7: dataset  ## the seventh fine-tune, which `make train-stage8` starts from (save its best.pt's model to weights/checkpoints/ to use it)
	$(BIN)/graspseg-train configs/partseg_dgcnn_mesh_finetune_stage7.toml $(ARGS)

train-stage6: dataset  ## the sixth fine-tune, which `make train-stage7` starts from (save its best.pt's model to weights/checkpoints/ to use it)
	$(BIN)/graspseg-train configs/partseg_dgcnn_mesh_finetune_stage6.toml $(ARGS)

train-stage5: dataset  ## the fifth fine-tune, which `make train-stage6` starts from (save its best.pt's model to weights/checkpoints/ to use it)
	$(BIN)/graspseg-train configs/partseg_dgcnn_mesh_finetune_stage5.toml $(ARGS)

train-stage4: dataset  ## the fourth fine-tune, which `make train-stage5` starts from (save its best.pt's model to weights/checkpoints/ to use it)
	$(BIN)/graspseg-train configs/partseg_dgcnn_mesh_finetune_stage4.toml $(ARGS)

train-stage3: dataset  ## the third fine-tune, which `make train-stage4` starts from (save its best.pt's model to weights/checkpoints/ to use it)
	$(BIN)/graspseg-train configs/partseg_dgcnn_mesh_finetune_stage3.toml $(ARGS)

train-stage2: dataset  ## the second fine-tune, which `make train-stage3` starts from (save its best.pt's model to weights/checkpoints/ to use it)
	$(BIN)/graspseg-train configs/partseg_dgcnn_mesh_finetune_stage2.toml $(ARGS)

train-stage1: dataset  ## the first fine-tune, which `make train-stage2` starts from (save its best.pt's model to weights/checkpoints/ to use it)
	$(BIN)/graspseg-train configs/partseg_dgcnn_mesh_finetune.toml $(ARGS)

train-base: dataset  ## the 8-epoch run the first fine-tune starts from; copy its last.pt to weights/checkpoints/ to use it
	$(BIN)/graspseg-train configs/partseg_dgcnn_mesh_unweighted.toml $(ARGS)

SHIPPED_RUN := runs/partseg_dgcnn_mesh_finetune_stage13
SHIPPED_CHECKPOINT := weights/checkpoints/partseg_dgcnn_mesh_finetune_stage13.best.pt

export: dataset  ## the thirteenth fine-tune's best epoch (5), as shipped, taken from a fresh `make train` when there is one; needs the training split for the card's up-axis prior
	if [ -f $(SHIPPED_RUN)/epochs/epoch_05.pt ]; then cp $(SHIPPED_RUN)/epochs/epoch_05.pt $(SHIPPED_CHECKPOINT); else echo "no $(SHIPPED_RUN)/epochs: exporting the committed $(SHIPPED_CHECKPOINT)"; fi
	$(BIN)/graspseg-export $(SHIPPED_CHECKPOINT) --out weights/graspseg_dgcnn.pt

evaluate: install
	$(BIN)/graspseg-evaluate --weights weights/graspseg_dgcnn.pt --data data --write-card

BASELINES := pointnet pointnet2 dgcnn_knn_unweighted dgcnn_knn_weighted dgcnn_mesh_unweighted dgcnn_mesh_weighted

baselines: dataset  ## train the report's other methods, one after the other (resumable: ARGS=--resume)
	for b in $(BASELINES); do $(BIN)/graspseg-train configs/partseg_$$b.toml $(ARGS) || exit 1; done

export-baselines: dataset  ## export them to weights/baselines/ with their test-split metrics (the report has the rest); networks alone, no smoothing
	for b in $(BASELINES); do \
	  $(BIN)/graspseg-export runs/partseg_$$b/best.pt --out weights/baselines/$$b.pt --name graspseg-$$b --smoothing none && \
	  $(BIN)/graspseg-evaluate --weights weights/baselines/$$b.pt --data data --sets test --write-card || exit 1; done

report: dataset  ## reports/benchmark.md and its figures, from the committed weights (about 15 min)
	$(BIN)/graspseg-report --config configs/report_benchmark.toml --data data --out reports

bench: install  ## reports/performance.md (needs `hey`: apt-get install hey; a quiet machine, a few minutes)
	$(BIN)/python bench/performance.py --out reports/performance.md

openapi: install
	$(BIN)/graspseg-openapi

examples: install
	$(BIN)/graspseg-examples --out examples

neighbourhoods: install  ## the neighbourhood comparison in docs/neighbourhoods.md
	$(BIN)/python bench/neighbourhoods.py --out docs/neighbourhoods.md

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
