#!/usr/bin/env bash
# The shipped models, from nothing: dataset v2, the gripper autoencoder, PSSN for 2 and 3 contacts stage by
# stage, the accuracy table, then the ONNX export into models/ with its manifest. About two and a half hours on
# 2 CPU cores (README: the measured times); every step resumes where it stopped, so
# running it again after an interruption continues. Run from the repository root with the train extra:
#   pip install -e ".[data,train]" && bash training/ship.sh [data autoencoder pssn accuracy export]
# (pssn-2 or pssn-3 in place of pssn trains one chain alone; pssn-3-last export-3 retrains the shipped 3-finger
# model's last stage alone, from its own first two, as the shipped one was made on 2026-12-23; pssn-3-more then
# trains that stage 1000 steps more, as the one shipped on 2026-12-24 was; pssn-3-onpolicy export-3 and
# pssn-2-onpolicy export-2 train the 3- and 2-finger networks' last stages on their own lists, sessions 31 and 33.)
# The 4- and 5-finger models come after: the shipped 3-finger network grown to 4 and 5 fingers (training/grow.py:
# its three stages as they are, each added stage a copy of its last that does not look at the added member),
# measured on their own data and exported beside it (the weights they share with it stored once):
#   bash training/ship.sh many   (data-many grow-many accuracy-many export-many: about 50 minutes, nearly all of it
#   the data, `cpu-many-wide`, on 2 cores)
# pssn-many trains 4- and 5-finger chains on that data instead (from the shipped 3-finger network, every stage
# retrained): measured below the grown networks and the baseline (docs/design-notes.md "Known gaps").
# pssn-many-onpolicy export-many-onpolicy then trains the grown 4- and 5-finger networks' last stages on their own
# lists (sessions 32-33, training/onpolicy.py, configs onpolicy-4 and onpolicy-5; about 55 min on one core each,
# side by side) and ships them in their place.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${DATA:-data/dataset/cpu}
RUNS=${RUNS:-runs}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}  # the PSSN chains run side by side, one core each

STEPS=${*:-data autoencoder pssn accuracy export}
STEPS=$(for s in $STEPS; do [ "$s" = many ] && echo data-many grow-many accuracy-many export-many || echo "$s"; done)
AE=${AE:-$RUNS/autoencoder/last.pt}  # AE=models/gripper_encoder.onnx trains on the shipped encoder's features
LATER_2=1500  # steps of each later stage (stage 1's are the config's)
LATER_3=1000
LATER_4=${LATER_4:-400}  # (4 and 5: override from the environment, e.g. LATER_4=600 LATER_5=600)
LATER_5=${LATER_5:-400}
DATA_MANY=${DATA_MANY:-data/dataset/cpu-many-wide}
PSSN_SET=${PSSN_SET:-}  # more --set for every PSSN stage, space-separated, e.g. PSSN_SET="rotate_z=true seed=1"
EXTRA=()
for kv in $PSSN_SET; do EXTRA+=(--set "$kv"); done
ENCODER=models/gripper_encoder.onnx  # the 4- and 5-finger chains train on the shipped encoder's features
BASE3=${BASE3:-7fec31c}  # the commit whose models/ hold the 3-finger model of 2026-12-22 (pssn-3-last starts there)
BASE3_ONPOLICY=${BASE3_ONPOLICY:-48970b4}  # ... and the one of 2026-12-24 (pssn-3-onpolicy and grow-many start there)
BASE_MANY_ONPOLICY=${BASE_MANY_ONPOLICY:-04d9a65}  # the commit whose models/ hold the grown 4- and 5-finger networks
MANY_ONPOLICY=${MANY_ONPOLICY:-"4 5"}  # the finger counts pssn-many-onpolicy and export-many-onpolicy make
BASE2_ONPOLICY=${BASE2_ONPOLICY:-85374d6}  # models/ with the 2-finger network of 2026-12-17 (pssn-2-onpolicy starts there)

recover_at() {  # recover_at COMMIT GRAPH OUT: that commit's models/GRAPH recovered as a checkpoint (model_export.recover)
    local dir="$RUNS/models-$1"
    mkdir -p "$dir" "$(dirname "$3")"
    [ -d "$dir/models" ] || git archive "$1" models | tar -x -C "$dir"
    python -m model_export.recover "$dir/models" "$2" "$3"
}

train_onpolicy() {  # train_onpolicy N INIT: the N-finger network INIT's last stage on its own lists (config
    # onpolicy-N, training/onpolicy.py) into RUNS/onpolicy-N, its progress in RUNS/onpolicy-N.log
    unigrasp train onpolicy --config "onpolicy-$1" --out "$RUNS/onpolicy-$1" --init "$2" --quiet > "$RUNS/onpolicy-$1.log" 2>&1
}

export_onpolicy() {  # export_onpolicy N STEPS: RUNS/onpolicy-N into models/ in place of the N-finger network, the
    # other models kept byte for byte (its labels are its own: the config in the manifest's training record; the card
    # stays its start's)
    unigrasp export --out models --add --pssn "$RUNS/onpolicy-$1/average.pt" --k 256 \
        --command "bash training/ship.sh $2" --command "at $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
}

last3() {  # last3 OUT INIT: the 3-finger stage 3 alone, from INIT, on $DATA, averaged over its last 500 steps
    unigrasp train pssn --config pssn-3 --set dataset="$DATA" --set autoencoder="$ENCODER" \
        --set balance_hands=true --set average_last=500 --out "$1" --stage 3 --init "$2" --steps "$LATER_3" \
        "${EXTRA[@]}" --quiet > "$1.log" 2>&1
}

three() {  # the 3-finger model's last stage folder: the last of pssn-3-onpolicy, pssn-3-more, pssn-3-last that ran
    if [ -f "$RUNS/onpolicy-3/average.pt" ]; then echo "$RUNS/onpolicy-3"
    elif [ -d "$RUNS/pssn-3-more/stage3" ]; then echo "$RUNS/pssn-3-more/stage3"; else echo "$RUNS/pssn-3-last/stage3"; fi
}

weights() {  # the weights a finished stage folder gives: its average.pt (average_last set), else last.pt
    if [ -f "$1/average.pt" ]; then echo "$1/average.pt"; else echo "$1/last.pt"; fi
}

pssn() {  # pssn N STEPS_LATER_STAGES [DATA FEATURES INIT] (stage 1 trains for the config's steps, from INIT if given)
    local n=$1 later=$2 data=${3:-$DATA} features=${4:-$AE} init=${5:-} out="$RUNS/pssn-$1"
    unigrasp train pssn --config "pssn-$n" --set dataset="$data" --set autoencoder="$features" --out "$out" \
        ${init:+--init "$init"} "${EXTRA[@]}" --quiet
    for s in $(seq 2 "$n"); do
        unigrasp train pssn --config "pssn-$n" --set dataset="$data" --set autoencoder="$features" --out "$out" \
            --stage "$s" --init "$(weights "$out/stage$((s - 1))")" --steps "$later" "${EXTRA[@]}" --quiet
    done
}

for step in $STEPS; do
    echo "== $step ($(date -u +%H:%M:%S))"
    case $step in
    data)
        unigrasp dataset build --config cpu --out "$DATA" --workers 2
        unigrasp dataset card "$DATA"  # -> $DATA/card.md, card.json (docs/dataset-card.md: the reviewed copy)
        ;;
    autoencoder)
        unigrasp train autoencoder --config autoencoder --out "$RUNS/autoencoder" --quiet
        ;;
    pssn)  # the two chains side by side, one core each; their progress in $RUNS/pssn-N.log
        mkdir -p "$RUNS"
        pssn 2 "$LATER_2" > "$RUNS/pssn-2.log" 2>&1 &
        p2=$!
        pssn 3 "$LATER_3" > "$RUNS/pssn-3.log" 2>&1 &
        p3=$!
        wait $p2
        wait $p3
        ;;
    pssn-2 | pssn-3)  # one chain alone (when the other core is busy)
        mkdir -p "$RUNS"
        n=${step#pssn-}
        later="LATER_$n"
        pssn "$n" "${!later}" > "$RUNS/pssn-$n.log" 2>&1
        ;;
    pssn-3-last)  # the shipped 3-finger model's way (2026-12-23): the stages 1-2 of the model shipped 2026-12-22
        # (commit $BASE3, recovered from its ONNX file; its stage 3 is where the retrain starts), stage 3 retrained
        # on $DATA for LATER_3 steps with its weights averaged over the last 500 (training/config.py average_last)
        recover_at "$BASE3" pssn_3f.onnx "$RUNS/recovered/pssn-3-base.pt"
        last3 "$RUNS/pssn-3-last" "$RUNS/recovered/pssn-3-base.pt"
        ;;
    pssn-3-more)  # the shipped 3-finger model's way since 2026-12-24 (session 21): pssn-3-last's stage 3 trained
        # LATER_3 steps more from its averaged weights (a fresh optimiser), averaged over its last 500
        last3 "$RUNS/pssn-3-more" "$(weights "$RUNS/pssn-3-last/stage3")"
        ;;
    pssn-3-onpolicy)  # session 31: the last stage of the 3-finger model shipped 2026-12-24 (commit $BASE3_ONPOLICY,
        # recovered from its ONNX file) trained on its own lists: its first 48 sets on training-split clouds checked
        # by the oracle, then 1500 steps on them (training/onpolicy.py, config onpolicy-3)
        recover_at "$BASE3_ONPOLICY" pssn_3f.onnx "$RUNS/recovered/pssn-3-more.pt"
        train_onpolicy 3 "$RUNS/recovered/pssn-3-more.pt"
        ;;
    pssn-2-onpolicy)  # session 33: the 2-finger network shipped 2026-12-17 (commit $BASE2_ONPOLICY, recovered from its
        # ONNX file) with its last stage trained on its own lists as the 3-finger one's (config onpolicy-2)
        recover_at "$BASE2_ONPOLICY" pssn_2f.onnx "$RUNS/recovered/pssn-2-base.pt"
        train_onpolicy 2 "$RUNS/recovered/pssn-2-base.pt"
        ;;
    export-2)  # that network into models/ in place of the 2-finger one
        export_onpolicy 2 "pssn-2-onpolicy export-2"
        ;;
    export-3)  # the 3-finger model alone into models/, the other models kept byte for byte
        made="pssn-3-last pssn-3-more"
        card=(--dataset-card "$DATA/card.json")
        if [ "$(three)" = "$RUNS/onpolicy-3" ]; then
            made=pssn-3-onpolicy
            card=()  # its labels are its own (the config in the manifest's training record); the card stays its start's
        fi
        unigrasp export --out models --add --pssn "$(weights "$(three)")" --k 256 "${card[@]}" \
            --command "bash training/ship.sh $made export-3" --command "at $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
        ;;
    accuracy)
        python benchmarks/accuracy.py --dataset "$DATA" --autoencoder "$AE" --pssn "$(weights "$RUNS/pssn-2/stage2")"
        python benchmarks/accuracy.py --dataset "$DATA" --autoencoder "$AE" --pssn "$(weights "$RUNS/pssn-3/stage3")" \
            --merge --results
        ;;
    export)
        unigrasp export --out models --autoencoder "$AE" \
            --pssn "$(weights "$RUNS/pssn-2/stage2")" --pssn "$(weights "$(three)")" --k 256 \
            --dataset-card "$DATA/card.json" --accuracy results/accuracy.json \
            --command "bash training/ship.sh" --command "at $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
        ;;
    data-many)
        unigrasp dataset build --config "$(basename "$DATA_MANY")" --out "$DATA_MANY" --workers 2
        unigrasp dataset card "$DATA_MANY"
        ;;
    grow-many)  # the 3-finger network of 2026-12-24 (commit $BASE3_ONPOLICY) grown to 4 and 5 fingers (no training:
        # training/grow.py), as the grown networks were made; the 3-finger network shipped since has another stage 3
        mkdir -p "$RUNS/grown"
        recover_at "$BASE3_ONPOLICY" pssn_3f.onnx "$RUNS/recovered/pssn-3-more.pt"
        python -m training.grow "$RUNS/recovered/pssn-3-more.pt" "$RUNS/grown/pssn-4.pt" --fingers 4
        python -m training.grow "$RUNS/recovered/pssn-3-more.pt" "$RUNS/grown/pssn-5.pt" --fingers 5
        ;;
    pssn-many)  # the 4- and 5-finger chains side by side, one core each, from the shipped 3-finger network
        mkdir -p "$RUNS"
        python -m model_export.recover models pssn_3f.onnx "$RUNS/recovered/pssn-3.pt"
        pssn 4 "$LATER_4" "$DATA_MANY" "$ENCODER" "$RUNS/recovered/pssn-3.pt" > "$RUNS/pssn-4.log" 2>&1 &
        p4=$!
        pssn 5 "$LATER_5" "$DATA_MANY" "$ENCODER" "$RUNS/recovered/pssn-3.pt" > "$RUNS/pssn-5.log" 2>&1 &
        p5=$!
        wait $p4
        wait $p5
        ;;
    pssn-many-onpolicy)  # session 32: a grown network (commit $BASE_MANY_ONPOLICY, recovered from its ONNX file)
        # with its last stage trained on its own lists (configs onpolicy-N), for each N of MANY_ONPOLICY side by side,
        # one core each. Both shipped: 5 (the Shadow) in session 32, 4 (the allegro) in session 33 on the larger
        # choosing build `cpu-many-test` (docs/RESULTS.md "PSSN accuracy", sessions 32 and 33)
        pids=()
        for n in $MANY_ONPOLICY; do
            recover_at "$BASE_MANY_ONPOLICY" "pssn_${n}f.onnx" "$RUNS/recovered/pssn-$n-grown.pt"
            train_onpolicy "$n" "$RUNS/recovered/pssn-$n-grown.pt" &  # recovered first, one at a time (one archive)
            pids+=($!)
        done
        for p in "${pids[@]}"; do wait "$p"; done
        ;;
    export-many-onpolicy)  # those networks into models/ in place of the grown ones, the other models kept byte for byte
        for n in $MANY_ONPOLICY; do
            export_onpolicy "$n" "pssn-many-onpolicy export-many-onpolicy (MANY_ONPOLICY=$n)"
        done
        ;;
    accuracy-many)  # rows added to results/accuracy.json beside the 2- and 3-finger ones
        python benchmarks/accuracy.py --dataset "$DATA_MANY" --autoencoder "$ENCODER" --splits test \
            --pssn "$RUNS/grown/pssn-4.pt" --pssn "$RUNS/grown/pssn-5.pt" --swap shadow:allegro allegro:shadow --merge
        ;;
    export-many)
        # their weights are the 3-finger network's, trained on $DATA: its card (they are measured on $DATA_MANY)
        unigrasp export --out models --add --pssn "$RUNS/grown/pssn-4.pt" --pssn "$RUNS/grown/pssn-5.pt" \
            --k 256 --dataset-card "$DATA/card.json" --accuracy results/accuracy.json \
            --command "bash training/ship.sh many" --command "at $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
        ;;
    *) echo "unknown step $step (data autoencoder pssn pssn-2 pssn-3 pssn-3-last pssn-3-more pssn-3-onpolicy pssn-2-onpolicy accuracy export export-2 export-3 many data-many grow-many pssn-many pssn-many-onpolicy export-many-onpolicy accuracy-many export-many)" >&2
       exit 2 ;;
    esac
done
