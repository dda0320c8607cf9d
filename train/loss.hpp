#pragma once
// Losses between the policy and the oracle's action (one id per sample, in [0, classes)).
//   huber: PyTorch's HuberLoss / SmoothL1Loss (delta 1), mean over all B * classes elements,
//          between the softmax probabilities and the one-hot action (the paper's loss).
//   cross_entropy: PyTorch's CrossEntropyLoss on the logits, mean over the batch.
// Each returns the loss and writes (overwrites) its gradient w.r.t. its own input.
#include <string>

namespace raygate::train {

enum class LossKind { huber, cross_entropy };

// "huber" | "cross-entropy" (also "cross_entropy"); throws for anything else.
LossKind parse_loss_kind(const std::string& name);
std::string loss_kind_name(LossKind kind);

// probabilities [B, classes] -> loss; d_probabilities [B, classes] = dL/dp.
template <class T>
double huber_loss(const T* probabilities, const int* actions, int batch, int classes, T* d_probabilities);

// logits [B, classes] -> loss; d_logits [B, classes] = dL/dlogits = (softmax - onehot) / B.
template <class T>
double cross_entropy_loss(const T* logits, const int* actions, int batch, int classes, T* d_logits);

}  // namespace raygate::train
