//! OpenAPI schemas of internally tagged enums (`#[serde(tag = "type")]`).
//!
//! utoipa's derive describes such an enum as a `oneOf` of inline `allOf`s
//! (the payload's schema and an object holding the tag), which code
//! generators cannot dispatch on: they have no name for each alternative
//! and no discriminator. Here each alternative is a named component,
//! `<Union><Tag>` = `allOf` [the payload, `{"type": "<tag>"}`], and the union
//! is a `oneOf` of references to them with a `discriminator` whose `mapping`
//! names the component of every tag value.

use utoipa::openapi::schema::{
    AllOfBuilder, Discriminator, ObjectBuilder, OneOfBuilder, Schema, Type,
};
use utoipa::openapi::{Ref, RefOr};

/// One alternative of a tagged union.
pub(crate) struct Variant {
    /// The tag's value (`hello`).
    pub tag: &'static str,
    /// The payload's component name (`Hello`).
    pub payload: String,
    /// What the alternative means.
    pub description: &'static str,
}

/// A tagged union: its name, tag property and alternatives.
pub(crate) struct TaggedUnion {
    /// The union's component name (`ClientMessage`).
    pub name: &'static str,
    /// What the union is.
    pub description: &'static str,
    /// The tag property (`type`).
    pub property: &'static str,
    /// Every alternative, in declaration order.
    pub variants: Vec<Variant>,
}

impl TaggedUnion {
    /// Component name of the alternative tagged `tag`: the union's name and
    /// the tag in upper camel case (`ServerMessage` + `link_lost` →
    /// `ServerMessageLinkLost`).
    pub fn variant_name(&self, tag: &str) -> String {
        let mut name = self.name.to_owned();
        for word in tag.split('_') {
            let mut chars = word.chars();
            if let Some(first) = chars.next() {
                name.extend(first.to_uppercase());
                name.push_str(chars.as_str());
            }
        }
        name
    }

    /// The union: `oneOf` references with a `discriminator` mapping.
    pub fn schema(&self) -> RefOr<Schema> {
        let mut discriminator = Discriminator::new(self.property);
        let mut one_of = OneOfBuilder::new().description(Some(self.description));
        for v in &self.variants {
            let name = self.variant_name(v.tag);
            discriminator
                .mapping
                .insert(v.tag.to_owned(), format!("#/components/schemas/{name}"));
            one_of = one_of.item(Ref::from_schema_name(name));
        }
        RefOr::T(Schema::OneOf(
            one_of.discriminator(Some(discriminator)).build(),
        ))
    }

    /// The alternatives' components, each the payload with the tag added.
    pub fn variant_schemas(&self) -> Vec<(String, RefOr<Schema>)> {
        self.variants
            .iter()
            .map(|v| {
                let tag = ObjectBuilder::new()
                    .schema_type(Type::Object)
                    .property(
                        self.property,
                        ObjectBuilder::new()
                            .schema_type(Type::String)
                            .enum_values(Some([v.tag])),
                    )
                    .required(self.property);
                let schema = AllOfBuilder::new()
                    .item(Ref::from_schema_name(&v.payload))
                    .item(tag)
                    .description(Some(v.description))
                    .build();
                (self.variant_name(v.tag), RefOr::T(Schema::AllOf(schema)))
            })
            .collect()
    }
}

/// Implements `utoipa::PartialSchema` and `utoipa::ToSchema` for a tagged
/// enum: `tagged_schema!(Enum, "tag property", "description",
/// [("tag", Payload, "description"), ...])`. The payloads' own schemas (and
/// theirs, recursively) are registered with the union's, so that listing
/// the union among a document's components is enough.
macro_rules! tagged_schema {
    ($union:ident, $property:literal, $description:literal,
     [$(($tag:literal, $payload:ty, $variant_description:literal)),+ $(,)?]) => {
        impl $union {
            /// The union as an OpenAPI tagged union (see `tagged`).
            fn tagged_union() -> $crate::tagged::TaggedUnion {
                $crate::tagged::TaggedUnion {
                    name: stringify!($union),
                    description: $description,
                    property: $property,
                    variants: vec![$($crate::tagged::Variant {
                        tag: $tag,
                        payload: <$payload as utoipa::ToSchema>::name().into_owned(),
                        description: $variant_description,
                    }),+],
                }
            }
        }

        impl utoipa::PartialSchema for $union {
            fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
                Self::tagged_union().schema()
            }
        }

        impl utoipa::ToSchema for $union {
            fn schemas(
                schemas: &mut Vec<(
                    String,
                    utoipa::openapi::RefOr<utoipa::openapi::schema::Schema>,
                )>,
            ) {
                $(
                    schemas.push((
                        <$payload as utoipa::ToSchema>::name().into_owned(),
                        <$payload as utoipa::PartialSchema>::schema(),
                    ));
                    <$payload as utoipa::ToSchema>::schemas(schemas);
                )+
                schemas.extend(Self::tagged_union().variant_schemas());
            }
        }
    };
}

pub(crate) use tagged_schema;
