# app/train: the spread-against-error analysis of an ensemble (spread.h) and the validator's
# per-sample predictions it reads. Links LibTorch through tg_train (slow to link).
if(TARGET tg_train)
  tg_test(spread LIBS tg_train tg_policy tg_io LABELS torch TIMEOUT 300)
endif()
